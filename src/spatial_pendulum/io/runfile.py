"""Reading a run written by ``spatial-pendulum simulate``: the CSV (read with numpy)
or the NetCDF (read with xarray), checked column by column, and its metadata.

Every file is opened through :mod:`spatial_pendulum.io.files` (a regular file,
within its limit). The CSV is read a block of rows at a time and kept column by
column, so that memory follows the samples (8 bytes a value), never the text; its
SHA-256 is computed on the same pass (:attr:`RunFile.sha256`).

The metadata of ``run.csv`` is looked for in ``run.csv.json`` first, then in the
older ``run.json``; a NetCDF carries it in its ``metadata_json`` attribute (tried
first), else beside it like a CSV. A metadata file that does not describe the run
it sits next to (other columns or another number of samples, e.g. a ``run.json``
left by another output of the same name) is not used, and :attr:`RunFile.notes`
says so. Every problem with the run itself is a one-line
:class:`~spatial_pendulum.errors.ConfigError` naming the file.
"""

from __future__ import annotations

import hashlib
import io
import os
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import IO, Any

import numpy as np

from spatial_pendulum.errors import ConfigError, SolverError
from spatial_pendulum.integrate.budget import Cost
from spatial_pendulum.io.files import (
    RUN_FILE_LIMIT,
    TEXT_FILE_LIMIT,
    blocks,
    open_regular,
    parse_json,
    read_text_bounded,
)
from spatial_pendulum.simulation.trajectory import UNITS

#: The columns of a run, in the order ``simulate`` writes them.
COLUMNS: tuple[str, ...] = tuple(UNITS)
#: File name suffixes read as CSV and as NetCDF (lower case).
CSV_SUFFIXES = (".csv",)
NETCDF_SUFFIXES = (".nc", ".nc4", ".netcdf")
#: The longest line of a run's CSV [bytes]: a row of ``simulate`` is under 250 (ten
#: columns of 25 characters at most); a longer one is not a run's.
CSV_LINE_LIMIT = 4096


@dataclass(frozen=True)
class RunFile:
    """A run read from disk.

    Attributes
    ----------
    path : Path
        The run file.
    data : Mapping[str, ndarray]
        Every column read (those of :data:`COLUMNS` by default, :func:`read_run`),
        read-only float64 arrays of one length.
    metadata : Mapping or None
        The run's metadata (``inputs``, ``method``, ``settings``, ...), or None when
        there is none that describes this run.
    metadata_source : str or None
        Where the metadata came from: a file path, or ``"<path>:metadata_json"``.
    notes : tuple of str
        What a reader should know (a metadata file that was passed over, and why).
    sha256 : str or None
        The SHA-256 (hex) of the run file's bytes, as read (None for a RunFile
        built in code).
    """

    path: Path
    data: Mapping[str, np.ndarray]
    metadata: Mapping[str, Any] | None = None
    metadata_source: str | None = None
    notes: tuple[str, ...] = field(default=())
    sha256: str | None = None

    def __post_init__(self) -> None:
        for a in self.data.values():
            a.flags.writeable = False
        object.__setattr__(self, "data", MappingProxyType(dict(self.data)))

    @property
    def samples(self) -> int:
        return int(self.data["t"].size)


def metadata_candidates(path: str | os.PathLike[str]) -> list[Path]:
    """The metadata files a run may have, preferred first: ``<name>.json``
    (``run.csv.json``), then ``<stem>.json`` (``run.json``)."""
    p = Path(path)
    return [p.with_name(p.name + ".json"), p.with_suffix(".json")]


def read_run(path: str | os.PathLike[str], *, columns: Sequence[str] = COLUMNS,
             optional: Sequence[str] = ()) -> RunFile:
    """Read the run file ``path`` (``.csv`` or ``.nc``) and its metadata.

    ``columns``: those it must have (default :data:`COLUMNS`, a run of ``simulate``;
    a recorded run of a rig has fewer, ``t, theta, phi``); ``optional``: those read
    where it has them (``theta_dot, phi_dot``). :attr:`RunFile.data` holds both.

    Raises
    ------
    ConfigError
        The file is missing, unreadable, not a run (columns missing or repeated,
        values not numbers or not finite, fewer than two samples, times not
        increasing), its format is unknown from its name, or its metadata file is
        not valid JSON.
    """
    p = Path(path)
    want = _Wanted(tuple(columns), tuple(n for n in optional if n not in columns))
    suffix = p.suffix.lower()
    embedded: tuple[Mapping[str, Any], str] | None = None
    with open_regular(p, what="run file", limit=RUN_FILE_LIMIT,
                      expected="a .csv or .nc file") as fh:
        if suffix in CSV_SUFFIXES:
            data, digest = _read_csv(p, fh, want)
        elif suffix in NETCDF_SUFFIXES:
            data, embedded, digest = _read_netcdf(p, fh, want)
        else:
            raise ConfigError(f"run file {str(p)!r}: unknown format; expected a .csv or .nc "
                              "file written by spatial-pendulum simulate")
    _check(p, data)
    meta, source, notes = _metadata(p, data, embedded, want.required)
    return RunFile(p, data, meta, source, tuple(notes), digest)


def _lines(p: Path, fh: IO[bytes], h: Any) -> Iterator[tuple[int, str]]:
    """The rest of the open CSV in blocks of whole lines: (the number of the block's
    first line, its text), read within :data:`RUN_FILE_LIMIT`, every byte hashed
    into ``h``; a line longer than :data:`CSV_LINE_LIMIT` is refused."""
    lineno, carry = 2, b""
    for block in blocks(fh, what="run file", name=repr(str(p)), limit=RUN_FILE_LIMIT):
        h.update(block)
        block = carry + block
        cut = block.rfind(b"\n") + 1
        if len(block) - cut > CSV_LINE_LIMIT:
            at = lineno + block.count(b"\n", 0, cut)
            raise ConfigError(f"run file {str(p)!r}: line {at} is longer than "
                              f"{CSV_LINE_LIMIT} bytes; not a run's CSV")
        carry = block[cut:]
        if cut:
            yield lineno, block[:cut].decode("utf-8")
            lineno += block.count(b"\n", 0, cut)
    if carry:
        yield lineno, carry.decode("utf-8")


@dataclass(frozen=True)
class _Wanted:
    """The columns a reader must find and those it reads where they are."""

    required: tuple[str, ...]
    optional: tuple[str, ...]

    def present(self, names: Sequence[str]) -> tuple[str, ...]:
        return self.required + tuple(n for n in self.optional if n in names)


def _read_csv(p: Path, fh: IO[bytes], want: _Wanted) -> tuple[dict[str, np.ndarray], str]:
    """The columns ``want`` of a run's CSV (others are read and left), and the SHA-256
    of the file."""
    shown = repr(str(p))
    h = hashlib.sha256()
    try:
        head = fh.readline(CSV_LINE_LIMIT + 1)
        h.update(head)
        header = head.decode("utf-8")
        if not header.strip():
            raise ConfigError(f"run file {shown} is empty; expected a header "
                              f"{','.join(want.required)}")
        if len(head) > CSV_LINE_LIMIT:
            raise ConfigError(f"run file {shown}: its header is longer than {CSV_LINE_LIMIT} "
                              "bytes; not a run's CSV")
        names = [n.strip() for n in header.strip().split(",")]
        _check_names(p, names, want.required)
        present = want.present(names)
        wanted = [names.index(n) for n in present]
        columns = _Columns(len(present), os.fstat(fh.fileno()).st_size)
        seen = False
        for lineno, text in _lines(p, fh, h):
            seen = seen or bool(text.strip())
            try:
                with warnings.catch_warnings():  # a block of comments only: no data
                    warnings.simplefilter("ignore", UserWarning)
                    values = np.loadtxt(io.StringIO(text), delimiter=",", dtype=float,
                                        ndmin=2)
            except ValueError:
                raise ConfigError(f"run file {shown} is not a CSV of numbers: "
                                  f"{_first_bad_line(text, names, lineno)}") from None
            if values.size == 0:
                continue
            if values.shape[1] != len(names):
                raise ConfigError(f"run file {shown}: {values.shape[1]} values per row, "
                                  f"the header names {len(names)} columns")
            columns.append(values[:, wanted], len(text))
    except UnicodeDecodeError:
        raise ConfigError(f"run file {shown} is not a text CSV file") from None
    except OSError as exc:
        raise ConfigError(f"run file {shown} cannot be read: "
                          f"{exc.strerror or exc}") from None
    if not seen:
        raise ConfigError(f"run file {shown} has a header but no samples")
    return dict(zip(present, columns.result(), strict=True)), h.hexdigest()


class _Columns:
    """Columns filled a block of rows at a time, in arrays sized from the file: the
    rows it may hold, from the bytes per row seen so far, grown by half where more
    came, and cut to the rows read at the end (in place: no second copy)."""

    def __init__(self, n: int, file_bytes: int):
        self._file_bytes = file_bytes
        self._cols = [np.empty(0) for _ in range(n)]
        self._rows = 0
        self._text = 0

    def append(self, block: np.ndarray, text_bytes: int) -> None:
        m = block.shape[0]
        self._text += text_bytes
        need = self._rows + m
        if need > self._cols[0].size:
            per_row = max(1.0, self._text / need)
            cap = max(need, int(self._file_bytes / per_row * 1.02) + 1024,
                      int(self._cols[0].size * 1.5))
            for c in self._cols:
                c.resize(cap, refcheck=False)
        for j, c in enumerate(self._cols):
            c[self._rows:need] = block[:, j]
        self._rows = need

    def result(self) -> list[np.ndarray]:
        for c in self._cols:
            c.resize(self._rows, refcheck=False)
        return self._cols


def _first_bad_line(rest: str, names: list[str], start: int = 2) -> str:
    """Where the rows stop being numbers: the line of the file (``rest`` begins at
    line ``start``; the header is line 1) and the column."""
    for lineno, line in enumerate(rest.splitlines(), start=start):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = line.split(",")
        if len(fields) != len(names):
            return f"line {lineno} has {len(fields)} values, the header names {len(names)}"
        for name, value in zip(names, fields, strict=True):
            try:
                float(value)
            except ValueError:
                return f"line {lineno}, column {name!r}: {value.strip()!r} is not a number"
    return "numpy could not read the values"


def _check_names(p: Path, names: list[str], required: tuple[str, ...] = COLUMNS) -> None:
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ConfigError(f"run file {str(p)!r}: column {repeated[0]!r} appears more than "
                          "once in the header")
    missing = [n for n in required if n not in names]
    if missing:
        raise ConfigError(f"run file {str(p)!r} lacks the column(s) {', '.join(missing)}; "
                          f"expected {','.join(required)}"
                          + (" (as written by spatial-pendulum simulate)"
                             if required == COLUMNS else ""))


def _declared_rows(fh: IO[bytes]) -> int:
    """The samples a NetCDF-4 file declares (its dimension ``t``; 0 without one), read
    from its header by h5netcdf, nothing decoded; ``fh`` left at its start."""
    import h5netcdf

    with h5netcdf.File(fh, "r") as f:
        dim = f.dimensions.get("t")
        rows = 0 if dim is None else int(dim.size)
    fh.seek(0)
    return rows


def _decoded_cost(p: Path, rows: int, columns: int = len(COLUMNS)) -> Cost:
    """What decoding a NetCDF run of ``rows`` samples holds in memory: each column as
    xarray decodes it and its contiguous float64 copy (a file of a few kB may declare
    1e10 samples, its values the fill value: the file's size bounds nothing)."""
    return Cost(f"run file {str(p)!r}", "the run file (a shorter run, or a larger output_dt)",
                f"{rows} samples x {columns} columns x 2 copies of 8 bytes",
                nbytes=rows * columns * 2 * 8)


def _read_netcdf(p: Path, fh: IO[bytes], want: _Wanted
                 ) -> tuple[dict[str, np.ndarray], tuple[Mapping[str, Any], str] | None, str]:
    """The columns of a run's NetCDF, read from the open file ``fh``, its embedded
    metadata and the SHA-256 of the file."""
    try:
        import xarray as xr
    except ImportError as exc:
        raise ConfigError(f"reading {str(p)!r} needs xarray, got ImportError: {exc}; "
                          "install it (pip install xarray h5netcdf)") from None
    try:
        rows = _declared_rows(fh)  # before xarray, which loads the coordinate t whole
        _decoded_cost(p, rows, len(want.required) + len(want.optional)).check()
        ds = xr.open_dataset(fh, engine="h5netcdf")
    except ImportError as exc:
        raise ConfigError(f"reading {str(p)!r} needs h5netcdf, got ImportError: {exc}; "
                          "install it (pip install h5netcdf)") from None
    except OSError as exc:
        if isinstance(exc, PermissionError):
            raise ConfigError(f"run file {str(p)!r} cannot be read: "
                              f"{exc.strerror or exc}") from None
        raise ConfigError(f"run file {str(p)!r} is not a NetCDF-4 file") from None
    except SolverError:  # the declared samples past the memory limit: said as such
        raise
    except Exception as exc:  # xarray/h5netcdf raise many kinds on a broken file
        raise ConfigError(f"run file {str(p)!r} is not a readable NetCDF-4 file "
                          f"({type(exc).__name__})") from None
    with ds:
        names = [*ds.coords, *ds.data_vars]
        missing = [n for n in want.required if n not in names]
        if missing:
            raise ConfigError(f"run file {str(p)!r} lacks the variable(s) "
                              f"{', '.join(missing)}; expected {', '.join(want.required)}"
                              + (" (as written by spatial-pendulum simulate)"
                                 if want.required == COLUMNS else ""))
        data: dict[str, np.ndarray] = {}
        for n in want.present(names):
            a = ds[n]
            if a.ndim != 1 or a.dims != ("t",):
                raise ConfigError(f"run file {str(p)!r}: variable {n!r} has dimensions "
                                  f"{a.dims}, expected ('t',)")
            try:
                data[n] = np.ascontiguousarray(a.values, dtype=float)
            except (TypeError, ValueError):
                raise ConfigError(f"run file {str(p)!r}: variable {n!r} is not "
                                  "numeric") from None
        text = ds.attrs.get("metadata_json")
    h = hashlib.sha256()  # the file's bytes, a block at a time, once it read as a run
    fh.seek(0)
    for block in blocks(fh, what="run file", name=repr(str(p)), limit=RUN_FILE_LIMIT):
        h.update(block)
    embedded = None
    if text is not None:
        where = f"{p}:metadata_json"
        embedded = (_parse_json(str(text), where), where)
    return data, embedded, h.hexdigest()


def _check(p: Path, data: Mapping[str, np.ndarray]) -> None:
    n = data["t"].size
    if n < 2:
        raise ConfigError(f"run file {str(p)!r} has {n} sample(s); a plot needs at least 2")
    for name in data:
        bad = np.flatnonzero(~np.isfinite(data[name]))
        if bad.size:
            raise ConfigError(f"run file {str(p)!r}: column {name!r} is not finite at "
                              f"sample {int(bad[0])} (t = {float(data['t'][bad[0]])!r} s)")
    steps = np.diff(data["t"])
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        raise ConfigError(f"run file {str(p)!r}: times must increase, t = "
                          f"{float(data['t'][i + 1])!r} s follows t = {float(data['t'][i])!r} s")


def _parse_json(text: str, where: str) -> Mapping[str, Any]:
    if len(text) > TEXT_FILE_LIMIT:
        raise ConfigError(f"metadata {where!r} is {len(text)} characters, more than the "
                          f"limit of {TEXT_FILE_LIMIT} for metadata; fix or remove it")
    meta = parse_json(text, where=f"metadata {where!r}")
    if not isinstance(meta, dict):
        raise ConfigError(f"metadata {where!r} is not a JSON object; fix or remove it")
    return meta


def _describes(meta: Mapping[str, Any], data: Mapping[str, np.ndarray],
               required: tuple[str, ...] = COLUMNS) -> str | None:
    """None if ``meta`` may be the metadata of ``data``; otherwise why not."""
    samples = (meta.get("summary") or {}).get("samples")
    if isinstance(samples, int) and samples != data["t"].size:
        return f"it describes {samples} samples, the run has {data['t'].size}"
    columns = meta.get("columns")
    if isinstance(columns, list) and not set(required) <= set(columns):
        return "its columns are not those of the run"
    return None


def _metadata(p: Path, data: Mapping[str, np.ndarray],
              embedded: tuple[Mapping[str, Any], str] | None,
              required: tuple[str, ...] = COLUMNS
              ) -> tuple[Mapping[str, Any] | None, str | None, list[str]]:
    """The first metadata, in order of preference, that describes ``data``; a file
    after it is not read."""
    notes: list[str] = []
    sources: list[Path | tuple[Mapping[str, Any], str]] = [] if embedded is None else [embedded]
    sources += [c for c in metadata_candidates(p) if os.path.lexists(c)]
    for source in sources:
        if isinstance(source, Path):
            try:  # bounded; a FIFO, a device, a folder or an oversized file: passed over
                text = read_text_bounded(source, what="metadata file",
                                         expected="a JSON file")
            except ConfigError as exc:
                notes.append(f"{exc}; not used")
                continue
            meta, where = _parse_json(text, str(source)), str(source)
        else:
            meta, where = source
        why = _describes(meta, data, required)
        if why is None:
            return meta, where, notes
        notes.append(f"metadata {where!r} is not this run's ({why}); not used")
    return None, None, notes
