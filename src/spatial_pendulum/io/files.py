"""Every file a user hands the package, opened one way: regular files only, under a
size limit, and never read past it.

A path is opened without blocking (``O_NONBLOCK``: a FIFO with no writer opens at
once instead of waiting for one) and the *open descriptor* is ``fstat``-ed, so what
is checked is what is read, whatever a symbolic link pointed to and whatever the
path became after. Anything but a regular file (a FIFO, a character device such as
``/dev/zero``, a block device, a folder, a socket) is refused with one line naming
the file and what it is; so is a file larger than its limit, before a byte of it is
read. A file that grows while it is read (or one whose size ``stat`` does not know,
as files of ``/proc`` report 0) is read to its limit plus one byte at most, and
refused if that byte came. Symbolic links are followed (a configuration may be a
link): the file they lead to is the one checked.

The limits are here and nowhere else (``docs/errors.md``, "Limits on input files").
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from spatial_pendulum.errors import ConfigError

#: Bytes of a text input a person writes or a program writes beside a run: a
#: configuration, a sweep file, a torque table, a run's JSON metadata. 16 MiB is
#: some thousand times the largest of them in examples/ (a torque table of 16 MiB
#: holds about 500 000 rows) and little enough to read whole into memory.
TEXT_FILE_LIMIT = 16 * 2**20
#: Bytes of a run file read by ``plot`` and ``animate``, and the largest output that
#: ``simulate`` writes without ``--allow-long`` (10 GB; ``io/runs.py`` imports it as
#: ``MAX_OUTPUT_BYTES``): whatever simulate writes, plot and animate read. A CSV is
#: read in blocks of rows, so memory follows the samples (8 bytes per value), not the
#: text.
RUN_FILE_LIMIT = 10 * 10**9
#: Nesting of a JSON document (objects and arrays inside one another). The package's
#: metadata nests 4 levels deep; Python's parser and everything that walks the
#: result recurse once per level, so a deeper document is refused, not recursed.
JSON_DEPTH_LIMIT = 64
#: Bytes read at a time (hashing, streaming).
BLOCK_BYTES = 1 << 20


#: What a file that is not a regular file is, in words, by the test of its mode:
#: the one table of the input files here and the outputs of ``io/output.py``.
KINDS = ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a folder"),
         (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
         (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def kind(mode: int) -> str:
    """What a file of ``st_mode`` ``mode`` that is not a regular file is, in words
    (:data:`KINDS`; a symbolic link only where the mode is ``lstat``'s)."""
    return next((word for test, word in KINDS if test(mode)), "not a regular file")


def _size(n: int) -> str:
    if n >= 2**30:
        return f"{n} bytes ({n / 2**30:.3g} GiB)"
    return f"{n} bytes ({n / 2**20:.3g} MiB)" if n >= 2**20 else f"{n} bytes"


def _shown(path: Path, name: str) -> str:
    """The file as the messages show it; a symbolic link with what it leads to."""
    text = name
    try:
        if path.is_symlink():
            return f"{text} (a link to {str(path.resolve())!r})"
    except (OSError, ValueError, RuntimeError):
        pass
    return text


def _open(path: Path) -> int:
    """A read-only descriptor of ``path`` that no FIFO blocks and no terminal adopts.

    The one place a path is opened for reading (tests inject errors here).
    """
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    return os.open(path, flags)


def open_regular(path: str | os.PathLike[str], *, what: str, limit: int,
                 expected: str = "a regular file", name: str | None = None) -> IO[bytes]:
    """Open ``path`` for reading in binary, checked on its descriptor.

    ``what`` names the file in messages (``"config file"``), ``expected`` what it
    should be (``"a TOML file"``); ``name`` how to show the file (default: the
    path, quoted), e.g. as a configuration wrote it.

    Raises
    ------
    ConfigError
        One line naming ``what`` (``"config file"``, ``"run file"``, ...) and the
        file: it does not exist, cannot be opened, is not a regular file (and what
        it is), or is larger than ``limit`` bytes.
    """
    p = Path(path)
    name = repr(str(p)) if name is None else name
    if "\0" in str(p):
        raise ConfigError(f"{what} name must not contain NUL bytes, got {name}")
    try:  # what the name is, before it is opened: opening a device can act (a tape rewinds)
        st_name = os.stat(p)
    except OSError:
        st_name = None  # the open below says why (missing, permission, a loop of links)
    if st_name is not None and not stat.S_ISREG(st_name.st_mode):
        raise ConfigError(f"{what} {_shown(p, name)} is {kind(st_name.st_mode)}, expected "
                          f"{expected}")
    try:
        fd = _open(p)
    except FileNotFoundError:
        raise ConfigError(f"{what} {name} does not exist") from None
    except PermissionError:
        raise ConfigError(f"{what} {name} cannot be read: permission denied") from None
    except OSError as exc:
        if exc.errno == errno.ENXIO:  # a socket, or a device with nothing behind it
            raise ConfigError(f"{what} {_shown(p, name)} is not a regular file (a socket or "
                              f"device), expected {expected}") from None
        raise ConfigError(f"{what} {name} cannot be read: "
                          f"{exc.strerror or type(exc).__name__}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ConfigError(f"{what} {_shown(p, name)} is {kind(st.st_mode)}, expected "
                              f"{expected}")
        if st.st_size > limit:
            raise ConfigError(f"{what} {name} is {_size(st.st_size)}, more than the limit "
                              f"of {_size(limit)} for a {what}")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_error(what: str, name: str, exc: OSError) -> ConfigError:
    """The one line of an error met while reading an open file (``name``: quoted)."""
    return ConfigError(f"{what} {name} cannot be read: "
                       f"{exc.strerror or type(exc).__name__}")


def too_large(what: str, name: str, limit: int) -> ConfigError:
    """The one line of a file that went past ``limit`` while it was read."""
    return ConfigError(f"{what} {name} is more than the limit of {_size(limit)} "
                       f"for a {what} (it grew while it was read)")


def read_bytes_bounded(path: str | os.PathLike[str], *, what: str,
                       limit: int = TEXT_FILE_LIMIT, expected: str = "a regular file",
                       name: str | None = None) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    Raises :class:`ConfigError` as :func:`open_regular` does, and where the file
    held more than ``limit`` bytes when read.
    """
    shown = repr(str(path)) if name is None else name
    with open_regular(path, what=what, limit=limit, expected=expected, name=shown) as fh:
        try:
            data = fh.read(limit + 1)
        except OSError as exc:
            raise read_error(what, shown, exc) from None
    if len(data) > limit:
        raise too_large(what, shown, limit)
    return data


def read_text_bounded(path: str | os.PathLike[str], *, what: str,
                      limit: int = TEXT_FILE_LIMIT, expected: str = "a regular file",
                      name: str | None = None) -> str:
    """The UTF-8 text of the regular file ``path`` (see :func:`read_bytes_bounded`)."""
    shown = repr(str(path)) if name is None else name
    raw = read_bytes_bounded(path, what=what, limit=limit, expected=expected, name=shown)
    return decode_utf8(raw, what=what, name=shown)


def decode_utf8(raw: bytes, *, what: str, name: str) -> str:
    """``raw`` as UTF-8; an undecodable byte is one line naming the file (``name``,
    quoted), the byte and its offset."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what} {name} must be UTF-8 text, got byte "
                          f"{raw[exc.start]:#04x} at offset {exc.start}") from None


def blocks(fh: IO[bytes], *, what: str, name: str, limit: int) -> Iterator[bytes]:
    """The bytes of an open file in blocks, refused past ``limit`` in all."""
    total = 0
    while True:
        try:
            block = fh.read(BLOCK_BYTES)
        except OSError as exc:
            raise read_error(what, name, exc) from None
        if not block:
            return
        total += len(block)
        if total > limit:
            raise too_large(what, name, limit)
        yield block


def sha256_file(path: str | os.PathLike[str], *, what: str,
                limit: int = RUN_FILE_LIMIT) -> str:
    """The SHA-256 (hex) of a regular file's bytes, read a block at a time."""
    h = hashlib.sha256()
    with open_regular(path, what=what, limit=limit) as fh:
        for block in blocks(fh, what=what, name=repr(str(path)), limit=limit):
            h.update(block)
    return h.hexdigest()


def _depth(value: Any) -> int:
    """How deep objects and arrays nest in ``value`` (0: a scalar), without recursing."""
    deepest = 0
    stack = [(value, 1)]
    while stack:
        v, d = stack.pop()
        if not isinstance(v, dict | list):  # what json.loads makes: containers, scalars
            continue
        deepest = max(deepest, d)
        if d > JSON_DEPTH_LIMIT:
            break
        stack.extend((c, d + 1) for c in (v.values() if isinstance(v, dict) else v))
    return deepest


def parse_json(text: str, *, where: str) -> Any:
    """``text`` parsed as JSON, nested at most :data:`JSON_DEPTH_LIMIT` deep.

    Raises :class:`ConfigError`, one line naming ``where``: not JSON, or nested
    too deeply (refused before the rest of the package walks it).
    """
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{where} is not valid JSON: {exc.msg} at line {exc.lineno}; "
                          "fix or remove it") from None
    except RecursionError:
        raise ConfigError(f"{where} nests objects or arrays more than "
                          f"{JSON_DEPTH_LIMIT} levels deep; fix or remove it") from None
    if _depth(value) > JSON_DEPTH_LIMIT:
        raise ConfigError(f"{where} nests objects or arrays more than "
                          f"{JSON_DEPTH_LIMIT} levels deep; fix or remove it")
    return value
