"""MP4 through the ffmpeg that the PyPI package ``imageio-ffmpeg`` ships, with the
write checked: ffmpeg's exit status, its error output and the frames of the file
it wrote.

imageio-ffmpeg's own writer (``write_frames``) looks at none of them: on a full disk
ffmpeg printed "Error writing trailer: No space left on device", the writer
returned as if all went well, and the transaction committed an unplayable file
over the good one. Here ffmpeg runs as a process of its own, fed the frames on
its standard input; its error output is kept (not shown), and the file counts as
written only if ffmpeg exited with 0, printed no error (it runs at ``-v error``)
and the file reads back with every frame sent. Anything else is an ``OSError``
naming the file (the :class:`~spatial_pendulum.io.output.Transaction` that handed
out the path turns it into the command's one line and removes the file).
"""

from __future__ import annotations

import errno
import os
import re
import subprocess
import tempfile
from collections.abc import Iterable
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from spatial_pendulum.errors import MissingDependency

#: Encoder settings: H.264 in yuv420p (every player shows it), constant quality,
#: the index at the front (plays while loading).
ENCODER = ("-vcodec", "libx264", "-pix_fmt", "yuv420p", "-v", "error", "-crf", "20",
           "-preset", "medium", "-movflags", "+faststart")
#: Errors of the disk that ffmpeg names in its messages (by the C library's text):
#: the command's line then reads like every other writer's.
DISK_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EROFS,
               errno.EACCES)
#: The longest piece of ffmpeg's message quoted in an error.
QUOTE_CHARS = 200


def ffmpeg_exe() -> str:
    """The path of the ffmpeg of imageio-ffmpeg, or a one-line MissingDependency."""
    try:
        import imageio_ffmpeg
    except ImportError:
        raise MissingDependency("MP4 needs the package imageio-ffmpeg (it ships ffmpeg): "
                                "pip install 'spatial-pendulum[animate]', or write a .gif"
                                ) from None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError as exc:  # the package without its binary
        raise MissingDependency(f"MP4 needs the ffmpeg of imageio-ffmpeg, which is "
                                f"missing ({' '.join(str(exc).split())}); reinstall "
                                "imageio-ffmpeg, or write a .gif") from None


def encode_command(exe: str, path: Path, size: tuple[int, int], fps: float,
                   comment: str) -> list[str]:
    """ffmpeg reading raw RGB frames of ``size`` from its standard input and writing
    the MP4 ``path`` (the command imageio-ffmpeg's writer ran, the same bits)."""
    width, height = size
    return [exe, "-y", "-f", "rawvideo", "-vcodec", "rawvideo", "-s", f"{width}x{height}",
            "-pix_fmt", "rgb24", "-r", str(Fraction(fps).limit_denominator()),
            "-i", "-", "-an", *ENCODER, "-metadata", f"comment={comment}", "-f", "mp4",
            str(path)]


def write_mp4(path: Path, frames: Iterable[Any], fps: float, size: tuple[int, int],
              comment: str) -> int:
    """Frames (RGB arrays of ``size``: height x width x 3, uint8) as an H.264 MP4,
    streamed to ffmpeg; returns the number of frames. Raises ``OSError`` naming
    ``path`` when ffmpeg fails, reports an error or leaves a file without every
    frame."""
    exe = ffmpeg_exe()
    with tempfile.TemporaryFile() as log:
        sent, code = _encode(encode_command(exe, path, size, fps, comment), frames, log)
        log.seek(0)
        errors = log.read().decode("utf-8", errors="replace")
    if code != 0 or errors.strip():
        raise _failed(path, errors, f"ffmpeg exited with status {code}")
    got = frames_in(exe, path)
    if got != sent:
        raise OSError(errno.EIO, f"the file ffmpeg wrote holds {got} of the {sent} frames "
                      "sent", str(path))
    return sent


def _encode(cmd: list[str], frames: Iterable[Any], log: Any) -> tuple[int, int]:
    """Run ``cmd``, write every frame to its standard input; (frames sent, exit
    status). An exception of the frames (or Ctrl-C, a signal) kills ffmpeg."""
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                            stderr=log, start_new_session=True)  # Ctrl-C is ours to give
    stdin = proc.stdin
    assert stdin is not None
    sent = 0
    try:
        try:
            for frame in frames:
                stdin.write(np.ascontiguousarray(frame, dtype=np.uint8).data)
                sent += 1
            stdin.close()
        except BrokenPipeError:  # ffmpeg stopped reading: its status and message say why
            pass
        return sent, proc.wait()
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    finally:
        try:
            stdin.close()
        except OSError:
            pass


def frames_in(exe: str, path: Path) -> int:
    """The number of video frames of the file ``path`` as ffmpeg reads it back
    (the packets copied, nothing decoded); -1 if ffmpeg cannot read it."""
    proc = subprocess.run([exe, "-nostdin", "-v", "error", "-i", str(path), "-map", "0:v:0",
                           "-c", "copy", "-f", "null", "-progress", "pipe:1", "-nostats",
                           "-"], capture_output=True, text=True, errors="replace")
    counts = re.findall(r"^frame=(\d+)$", proc.stdout, flags=re.MULTILINE)
    if proc.returncode != 0 or proc.stderr.strip() or not counts:
        return -1
    return int(counts[-1])


def _failed(path: Path, errors: str, what: str) -> OSError:
    """The error of a failed encoding: the disk's error if ffmpeg names one (e.g.
    "No space left on device"), else ``what`` and ffmpeg's last message."""
    for code in DISK_ERRORS:
        if os.strerror(code) in errors:
            return OSError(code, os.strerror(code), str(path))
    lines = [re.sub(r"^\[[^\]]*\]\s*", "", line).strip() for line in errors.splitlines()]
    last = next((line for line in reversed(lines) if line), "")
    if len(last) > QUOTE_CHARS:
        last = last[:QUOTE_CHARS - 3] + "..."
    return OSError(errno.EIO, f"{what}: {last}" if last else what, str(path))
