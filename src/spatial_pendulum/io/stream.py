"""Writers that append a run's samples chunk by chunk: memory stays bounded by the
chunk, whatever the number of samples.

CSV: a header row, then full-precision rows (``repr``: every float reads back as the
same double). NetCDF-4 (through h5netcdf): an unlimited dimension ``t`` and one
float64 variable per column, with its CF attributes (``long_name``, ``units``; on ``t``
also ``standard_name`` and ``axis``: :mod:`spatial_pendulum.simulation.cf`), resized
and filled per chunk; the global attributes are written on closing. HDF5 is not
told about a full disk in a way it survives (it can crash the process), so before
each chunk the free space is checked against what the chunk needs, and a shortage
is an ``OSError(ENOSPC)`` naming the file, as a full disk is for the CSV writer.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: Room left free beside a NetCDF chunk for HDF5's own metadata and B-tree nodes.
NETCDF_MARGIN_BYTES = 4 << 20


def _named(exc: OSError, path: Path) -> OSError:
    """The same error, naming the file (Python's writes to an open file do not)."""
    if exc.filename:
        return exc
    return OSError(exc.errno, exc.strerror or str(exc), str(path))


def _hdf5_error(exc: OSError, path: Path) -> OSError:
    """HDF5's error as the system error it carries in its text (``errno = 28``, a
    many-line report), naming the file; the report on one line where it names none."""
    if exc.errno:  # h5py's: the errno with HDF5's whole report as its text
        return OSError(exc.errno, os.strerror(exc.errno), str(path))
    found = re.search(r"errno = (\d+)", str(exc))
    if found:
        code = int(found.group(1))
        return OSError(code, os.strerror(code), str(path))
    return OSError(errno.EIO, " ".join(str(exc).split()), str(path))


def _free_bytes(folder: Path) -> int:
    st = os.statvfs(folder)
    return st.f_bavail * st.f_frsize


class CsvAppender:
    """``columns`` written as a header, then rows appended per chunk."""

    def __init__(self, path: Path, columns: Sequence[str]):
        self.path = Path(path)
        self.columns = tuple(columns)
        self._fh = self.path.open("wb")
        self._fh.write((",".join(self.columns) + "\n").encode())
        self._ends = {0: self._fh.tell()}  # rows written -> end of the file there
        self.rows = 0

    def append(self, data: Mapping[str, np.ndarray]) -> None:
        block = np.column_stack([np.asarray(data[c], dtype=np.float64) for c in self.columns])
        text = "".join(",".join(map(repr, row)) + "\n" for row in block.tolist())
        try:
            self._fh.write(text.encode())
        except OSError as exc:
            raise _named(exc, self.path) from exc
        self.rows += block.shape[0]
        self._ends[self.rows] = self._fh.tell()

    def keep_rows(self, rows: int) -> None:
        """Cut the file back to its first ``rows`` rows, a chunk boundary: what an
        interruption left of a chunk, or a chunk the summary did not count yet."""
        end = self._ends[rows]
        try:
            self._fh.flush()
            self._fh.truncate(end)
            self._fh.seek(end)
        except OSError as exc:
            raise _named(exc, self.path) from exc
        self.rows = rows

    def close(self, attrs: Mapping[str, Any] | None = None) -> None:
        """Flush and close (a CSV carries no attributes: they go to its JSON)."""
        try:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
        except OSError as exc:
            raise _named(exc, self.path) from exc

    def abort(self) -> None:
        with contextlib.suppress(OSError):  # the unwritten rest of a full disk's buffer
            self._fh.close()


class NetcdfAppender:
    """A NetCDF-4 file with an unlimited ``t`` and one variable per column."""

    def __init__(self, path: Path, columns: Sequence[str], units: Mapping[str, str],
                 chunk: int = 1 << 16):
        import h5netcdf

        from spatial_pendulum.simulation.cf import variable_attrs

        self.path = Path(path)
        self.columns = tuple(columns)
        self._f = h5netcdf.File(self.path, "w")
        self._f.dimensions = {"t": None}
        self._vars = {}
        for c in self.columns:
            v = self._f.create_variable(c, ("t",), "f8", chunks=(chunk,))
            for key, value in variable_attrs(c, units[c]).items():
                v.attrs[key] = value
            self._vars[c] = v
        self.rows = 0
        self._open = True  # False from the first call of close: never closed twice

    def append(self, data: Mapping[str, np.ndarray]) -> None:
        m = int(np.asarray(data[self.columns[0]]).size)
        need = m * 8 * len(self.columns) + NETCDF_MARGIN_BYTES
        if _free_bytes(self.path.parent) < need:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.path))
        try:
            self._f.resize_dimension("t", self.rows + m)
            for c in self.columns:
                self._vars[c][self.rows:self.rows + m] = np.asarray(data[c], dtype=np.float64)
        except OSError as exc:  # the disk filled after the check (HDF5 writes a chunk)
            raise _hdf5_error(exc, self.path) from exc
        self.rows += m

    def keep_rows(self, rows: int) -> None:
        """Cut the variables back to their first ``rows`` rows (a chunk boundary)."""
        self._f.resize_dimension("t", rows)
        self.rows = rows

    def close(self, attrs: Mapping[str, Any] | None = None) -> None:
        if _free_bytes(self.path.parent) < NETCDF_MARGIN_BYTES:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.path))
        for k, v in (attrs or {}).items():
            self._f.attrs[k] = v
        try:
            self._close()
        except OSError as exc:
            raise _hdf5_error(exc, self.path) from exc

    def abort(self) -> None:
        """Close a file being thrown away, unless it was closed (or its close was
        tried and failed: HDF5 crashes on a second close of a file whose flush
        failed, as on a disk that filled after the check of :meth:`append`)."""
        if self._open:
            with contextlib.suppress(Exception):  # its own errors do not matter now
                self._close()

    def _close(self) -> None:
        """The one close of the file, tried once whatever it raises. h5netcdf closes
        a file again when it is garbage-collected (``__del__``) unless its close got
        through; after a failed one that second flush of a broken HDF5 file crashes
        the process (exit 139), so the file is marked closed for h5netcdf too."""
        self._open = False
        try:
            self._f.close()
        except BaseException:
            self._f._closed = True  # h5netcdf's own flag: its __del__ then does nothing
            _HDF5_BROKEN.set()
            raise


#: Set once an HDF5 file's close failed: the library's own teardown of that file at the
#: interpreter's exit then crashes the process (exit 139, with no Python object of the
#: file left), so the command line ends such a process without that teardown
#: (:func:`hdf5_broken`, ``cli.main.main``).
_HDF5_BROKEN = threading.Event()


def hdf5_broken() -> bool:
    """Whether an HDF5 file's close failed in this process (see ``_HDF5_BROKEN``)."""
    return _HDF5_BROKEN.is_set()


def appender(fmt: str, path: Path, columns: Sequence[str], units: Mapping[str, str]) -> Any:
    if fmt == "csv":
        return CsvAppender(path, columns)
    if fmt == "netcdf":
        return NetcdfAppender(path, columns, units)
    raise ValueError(f"format must be 'csv' or 'netcdf', got {fmt!r}")
