"""Frames of a run: the pendulum in 3-D (:mod:`spatial_pendulum.viz.scene`), a
fading trace of the tip, and the time and the energy error in a corner.

:func:`frame_times` chooses the frames' times from the playback speed and the frame
rate (:func:`frame_count` says how many, before any array is made),
:func:`resample` interpolates a run's samples onto them, and
:class:`Animation` draws them one after the other into one figure (matplotlib's
``Figure`` on its own Agg canvas, moved from frame to frame, not redrawn), handing
each out as an RGB array of exactly the requested size. Writing them as MP4, GIF
or a page is :mod:`spatial_pendulum.reports.animation`'s job.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from spatial_pendulum.errors import ConfigError, ParameterError
from spatial_pendulum.integrate.budget import FLOAT, Cost
from spatial_pendulum.model._equations import STATE
from spatial_pendulum.model.params import PendulumParams
from spatial_pendulum.viz.scene import (
    COLORS,
    Camera,
    Scene,
    draw_pendulum,
    pixels,
    scene,
    view_limits,
)

#: Defaults of the command line: frames per second of the file, simulated seconds
#: per second of playback, seconds of the tip's trace, picture size in pixels.
FPS = 25.0
SPEED = 1.0
TRACE = 1.0
SIZE = (640, 480)
#: Resolution at which the frames are drawn (only the sizes of lines and text in
#: points depend on it: a frame is exactly SIZE pixels).
FRAME_DPI = 100
#: The least and the most pixels of a frame's width and of its height.
SIZE_LIMITS = (16, 4096)
#: Floats an :class:`Animation` holds per frame: its time, the resampled columns,
#: the state, the energy error and the scene's points (5 x 3), with a margin for
#: the temporaries of the kinematics.
FRAME_VALUES = 48


#: The largest count :func:`frame_count` gives (a count beyond is given as this).
FRAME_COUNT_CAP = 2**53


def frame_count(t0: float, t1: float, *, fps: float = FPS, speed: float = SPEED) -> int:
    """How many frames :func:`frame_times` gives, ``floor((t1 - t0) fps / speed) + 1``,
    computed without an array (to be checked against a limit before anything is
    allocated); at most :data:`FRAME_COUNT_CAP`."""
    fps = _number("fps", fps, "a finite number > 0 (frames per second)", positive=True)
    speed = _number("speed", speed, "a finite number > 0 (simulated seconds per second)",
                    positive=True)
    step = speed / fps
    span = (t1 - t0) / step * (1 + 1e-12) if step > 0 else math.inf  # a last frame on t1
    return min(math.floor(min(span, float(FRAME_COUNT_CAP))), FRAME_COUNT_CAP - 1) + 1


def frame_times(t0: float, t1: float, *, fps: float = FPS, speed: float = SPEED
                ) -> np.ndarray:
    """The simulated times of the frames of a run from ``t0`` to ``t1`` [s]: one
    frame every ``speed / fps`` seconds of the run, from ``t0``, the last at or
    before ``t1`` (:func:`frame_count` frames)."""
    n = frame_count(t0, t1, fps=fps, speed=speed)
    if n == 1:  # the step may overflow (fps 5e-324): inf * 0 is no frame time
        return np.array([float(t0)])
    return t0 + (speed / fps) * np.arange(n)


def _number(name: str, value: Any, expected: str, *, positive: bool) -> float:
    """``value`` as a float, finite and > 0 (``positive``) or >= 0, else a one-line
    :class:`ConfigError` naming ``name``; a bool is no number."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)
    v = float(value) if ok else math.nan
    if not (math.isfinite(v) and (v > 0 if positive else v >= 0)):
        raise ConfigError(f"{name} must be {expected}, got {_show(value)}")
    return v


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _times(t: Any) -> np.ndarray:
    """The run's times as a 1-d float array, finite and not decreasing."""
    expected = "a non-empty 1-d array of finite times [s] that do not decrease"
    try:
        arr = np.asarray(t, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"t must be {expected}, got {_show(t)}") from None
    if arr.ndim != 1 or arr.size < 1:
        raise ConfigError(f"t must be {expected}, got shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ConfigError(f"t must be {expected}, got t[{bad[0]}] = {float(arr[bad[0]])!r}")
    down = np.flatnonzero(np.diff(arr) < 0)
    if down.size:
        i = int(down[0]) + 1
        raise ConfigError(f"t must be {expected}, got t[{i}] = {float(arr[i])!r} after "
                          f"{float(arr[i - 1])!r}")
    return arr


def _columns(columns: Any, n: int) -> dict[str, np.ndarray]:
    """The state columns and the energy, each a float array of the times' shape."""
    names = (*STATE, "energy")
    expected = f"a mapping holding {', '.join(names)}"
    if not isinstance(columns, Mapping):
        raise ConfigError(f"columns must be {expected}, got {type(columns).__name__}")
    missing = [name for name in names if name not in columns]
    if missing:
        raise ConfigError(f"columns must be {expected}, got no {missing[0]!r} (keys "
                          f"{_show(list(columns))})")
    out = {}
    for name in names:
        try:
            col = np.asarray(columns[name], dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise ConfigError(f"columns[{name!r}] must be an array of numbers, got "
                              f"{_show(columns[name])}") from None
        if col.shape != (n,):
            raise ConfigError(f"columns[{name!r}] must have the shape of t, ({n},), got "
                              f"{col.shape}")
        out[name] = col
    return out


def _size(size: Any) -> tuple[int, int]:
    """(width, height): two integers in :data:`SIZE_LIMITS` pixels."""
    lo, hi = SIZE_LIMITS
    expected = f"(width, height) in pixels, two integers from {lo} to {hi}"
    try:
        width, height = size
    except (TypeError, ValueError):
        raise ConfigError(f"size must be {expected}, got {_show(size)}") from None
    for v in (width, height):
        if isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Integral) \
                or not lo <= int(v) <= hi:
            raise ConfigError(f"size must be {expected}, got {_show(size)}")
    return int(width), int(height)


def resample(t: np.ndarray, columns: Mapping[str, np.ndarray], times: np.ndarray
             ) -> dict[str, np.ndarray]:
    """Every column at ``times`` (within ``t``), interpolated linearly between the
    samples (a sample's time gives that sample)."""
    return {name: np.interp(times, t, np.asarray(col, dtype=np.float64))
            for name, col in columns.items()}


def states(columns: Mapping[str, np.ndarray]) -> np.ndarray:
    """The state array (n, 4) of a run's columns (theta, phi, theta_dot, phi_dot)."""
    return np.column_stack([np.asarray(columns[name], dtype=np.float64) for name in STATE])


class Animation:
    """The frames of a run, drawn on demand.

    Parameters
    ----------
    params : PendulumParams
        The pendulum of the run (its lengths and geometry).
    t, columns : arrays
        The run's times and its columns ``theta``, ``phi``, ``theta_dot``,
        ``phi_dot`` and ``energy`` (e.g. ``RunFile.data``, or a Trajectory's
        ``columns()``).
    fps, speed : float
        Frames per second of playback; simulated seconds per second of playback.
    trace : float
        How many simulated seconds of the tip's path stay visible (fading; 0: none).
    size : (int, int)
        Width and height of every frame in pixels.
    camera : Camera
        The view (default: :class:`~spatial_pendulum.viz.scene.Camera`'s).
    title : str or None
        A line at the top of every frame.

    ``times`` are the frames' simulated times; :meth:`frame` returns frame ``i``
    as an array (height, width, 3) of uint8; :meth:`pixel` says where a point of
    the fixed frame appears in a frame.

    Raises
    ------
    ParameterError
        ``params`` is not a :class:`PendulumParams`.
    ConfigError
        Any other argument out of its range (``t`` empty, not finite or
        decreasing; a column missing or of another length than ``t``; ``fps`` or
        ``speed`` not > 0; ``trace`` < 0; ``size`` outside :data:`SIZE_LIMITS`),
        in one line naming it, what was expected and what came.
    SolverError
        More frames than memory holds (``fps`` / ``speed`` over the run's span,
        :data:`FRAME_VALUES` floats a frame, against
        :func:`~spatial_pendulum.integrate.budget.memory_limit`), the budget's line.
    """

    def __init__(self, params: PendulumParams, t: Any, columns: Mapping[str, Any], *,
                 fps: float = FPS, speed: float = SPEED, trace: float = TRACE,
                 size: tuple[int, int] = SIZE, camera: Camera | None = None,
                 title: str | None = None) -> None:
        from matplotlib.collections import LineCollection

        from spatial_pendulum.viz.common import new_figure

        if not isinstance(params, PendulumParams):
            raise ParameterError(f"params must be a PendulumParams, got "
                                 f"{type(params).__name__}")
        t = _times(t)
        cols = _columns(columns, t.size)
        width, height = _size(size)
        trace = _number("trace", trace, "a finite number >= 0 (seconds of the tip's path)",
                        positive=False)
        if camera is not None and not isinstance(camera, Camera):
            raise ConfigError(f"camera must be a Camera or None, got {type(camera).__name__}")
        if title is not None and not isinstance(title, str):
            raise ConfigError(f"title must be a str or None, got {type(title).__name__}")
        n = frame_count(float(t[0]), float(t[-1]), fps=fps, speed=speed)
        Cost("Animation", "fps or speed", f"{n:.4g} frames x {FRAME_VALUES} values of "
             f"{FLOAT} bytes", nbytes=n * FRAME_VALUES * FLOAT).check()
        self.params = params
        self.size = (width, height)
        self.times = frame_times(float(t[0]), float(t[-1]), fps=fps, speed=speed)
        self.fps, self.speed, self.trace = float(fps), float(speed), trace
        self.camera = camera or Camera()
        frames = resample(t, cols, self.times)
        self.energy_error = frames["energy"] - cols["energy"][0]
        self.scene: Scene = scene(params, self.times, states(frames))
        self._run: Scene = scene(params, t, states(cols))  # the trace follows every sample
        self._run_tip = self.camera.project(self._run.tip)

        fig = new_figure((width / FRAME_DPI, height / FRAME_DPI))
        fig.set_layout_engine("none")
        fig.set_dpi(FRAME_DPI)
        fig.set_facecolor("white")
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        ax.set_axis_off()
        xlim, ylim = view_limits(self.scene.reach, self.size)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        self.figure, self.ax = fig, ax
        self.artists = draw_pendulum(self.scene, 0, camera=self.camera, ax=ax)
        from matplotlib.colors import to_rgb

        self._trace_rgb = to_rgb(COLORS["trace"])
        self._trace = LineCollection([], linewidths=1.6, colors=COLORS["trace"], zorder=1.5)
        ax.add_collection(self._trace)
        self.artists["trace"] = self._trace
        self._triad(ax)
        self.artists["clock"] = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top",
                                        ha="left", fontsize=10, family="monospace")
        if title:
            self.artists["title"] = ax.text(0.98, 0.025, title, transform=ax.transAxes,
                                            va="bottom", ha="right", fontsize=8,
                                            color="#444444")

    def _triad(self, ax: Any) -> None:
        """Small arrows x0, y0, z0 in the lower left corner: which way is which."""
        right, up, _ = self.camera.basis()
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        origin = np.array([x0 + 0.09 * (x1 - x0), y0 + 0.11 * (y1 - y0)])
        scale = 0.06 * (y1 - y0)
        for name, e in (("x", (1.0, 0, 0)), ("y", (0, 1.0, 0)), ("z", (0, 0, 1.0))):
            d = scale * np.array([np.dot(e, right), np.dot(e, up)])
            ax.annotate("", xy=origin + d, xytext=origin,
                        arrowprops={"arrowstyle": "->", "color": "#555555", "lw": 1.0})
            ax.text(*(origin + 1.35 * d), f"${name}_0$", fontsize=8, color="#555555",
                    ha="center", va="center")

    @property
    def frames(self) -> int:
        return int(self.times.size)

    def clock_text(self, i: int) -> str:
        """The corner's text of frame ``i``: the time and the energy error."""
        return f"t = {self.times[i]:.3f} s\nE - E0 = {float(self.energy_error[i]):+.2e} J"

    def _trace_segments(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        t_now = self.times[i]
        run_t = self._run.t
        lo = int(np.searchsorted(run_t, t_now - self.trace, side="left"))
        hi = int(np.searchsorted(run_t, t_now, side="right"))
        pts = self._run_tip[lo:hi]
        now = self.camera.project(self.scene.tip[i])
        if pts.shape[0] == 0 or not np.array_equal(pts[-1], now):
            pts = np.vstack([pts, now[None, :]])
        if self.trace == 0 or pts.shape[0] < 2:
            return np.empty((0, 2, 2)), np.empty(0)
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        ages = t_now - np.append(run_t[lo:hi], t_now)[1:]
        alpha = np.clip(1.0 - ages / self.trace, 0.0, 1.0) ** 1.5
        return segs, alpha

    def draw(self, i: int) -> dict[str, Any]:
        """Move the artists to frame ``i``; returns them by name."""
        if not 0 <= i < self.frames:
            raise IndexError(f"frame {i} out of range 0..{self.frames - 1}")
        draw_pendulum(self.scene, i, camera=self.camera, ax=self.ax, artists=self.artists)
        segs, alpha = self._trace_segments(i)
        self._trace.set_segments(list(segs))
        rgba: Any = np.zeros((alpha.size, 4))
        rgba[:, :3] = self._trace_rgb
        rgba[:, 3] = alpha
        self._trace.set_color(rgba)
        self.artists["clock"].set_text(self.clock_text(i))
        return self.artists

    def frame(self, i: int) -> np.ndarray:
        """Frame ``i`` as an RGB array (height, width, 3) of uint8."""
        self.draw(i)
        canvas = self.figure.canvas
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        width, height = self.size
        if rgba.shape[:2] != (height, width):  # a rounding of the figure size
            raise RuntimeError(f"frame of {rgba.shape[1]} x {rgba.shape[0]} pixels, "
                               f"expected {width} x {height}")
        return np.ascontiguousarray(rgba[:, :, :3])

    def __iter__(self) -> Iterator[np.ndarray]:
        for i in range(self.frames):
            yield self.frame(i)

    def pixel(self, points: Any) -> np.ndarray:
        """Where points (..., 3) of the fixed frame appear in a frame: pixel
        positions (..., 2), x from the left, y from the top."""
        return pixels(self.camera.project(points), self.size, self.scene.reach)
