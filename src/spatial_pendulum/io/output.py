"""Writing results: atomically (temporary file, then rename), never over an
existing file unless asked, with metadata in every output."""

from __future__ import annotations

import contextlib
import contextvars
import errno
import hashlib
import json
import math
import os
import stat
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

from spatial_pendulum._version import __version__
from spatial_pendulum.errors import ConfigError, RunFailed
from spatial_pendulum.io.files import kind


@dataclass(frozen=True)
class Policy:
    """How outputs may be committed: ``force`` allows replacing existing *regular*
    files (never anything else), ``inputs`` are files that no output may be."""

    force: bool = False
    inputs: tuple[Path, ...] = ()
    #: Files committed under this policy so far (for the command line's last word).
    committed: list[Path] = field(default_factory=list, compare=False)


_POLICY: contextvars.ContextVar[Policy] = contextvars.ContextVar("output_policy",
                                                                  default=Policy())  # noqa: B039 - frozen


@contextlib.contextmanager
def policy(*, force: bool = False,
           inputs: Iterable[str | os.PathLike[str] | None] = ()) -> Iterator[Policy]:
    """Set the output policy of the commands run inside the block (the command line
    sets it from ``--force`` and the command's input files)."""
    pol = Policy(bool(force), tuple(Path(p) for p in inputs if p is not None))
    token = _POLICY.set(pol)
    try:
        yield pol
    finally:
        _POLICY.reset(token)


def current_policy() -> Policy:
    return _POLICY.get()


def check_target(p: Path, *, force: bool, name: str, pol: Policy | None = None) -> None:
    """Refuse an output path that is not a regular file (symbolic links, dangling
    ones included, devices, pipes, folders: with ``force`` too), an existing file
    without ``force``, or one of the inputs."""
    pol = pol or current_policy()
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise ConfigError(f"{name}: {str(p)!r} cannot be checked: {_reason(exc)}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{name}: {str(p)!r} is {kind(st.st_mode)}; outputs are written only as "
                          "regular files (not replaced with --force either)")
    for inp in pol.inputs:
        with contextlib.suppress(OSError):
            if os.path.samefile(p, inp):
                raise ConfigError(f"{name}: {str(p)!r} is the input file {str(inp)!r}; "
                                  "choose another output name")
    if not force:
        raise ConfigError(f"{name}: {str(p)!r} exists; pass --force to overwrite it")


def check_name(p: Path, name: str) -> None:
    """Refuse a file name longer than the file system takes (checked before a run)."""
    parent = p.parent if str(p.parent) else Path(".")
    try:
        name_max = os.pathconf(parent, "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    length = len(os.fsencode(p.name))
    if length > name_max:
        raise ConfigError(f"{name}: file name {p.name[:40]!r}... is {length} bytes long; the "
                          f"file system here takes at most {name_max}")


def _existing_folder(p: Path, name: str) -> Path:
    """The nearest folder above ``p`` that exists (the missing ones between are
    created by the commit, like ``mkdir -p``, and removed again on rollback); a file
    on the way is refused."""
    parent = p.parent if str(p.parent) else Path(".")
    while not parent.exists():
        if parent == parent.parent:
            break
        parent = parent.parent if str(parent.parent) else Path(".")
    if not parent.is_dir():
        raise ConfigError(f"{name}: {str(parent)!r} is not a folder (for {str(p)!r})")
    return parent


def check_output_path(path: str | os.PathLike[str], *, force: bool = False,
                      name: str = "--out") -> Path:
    """Refuse an output path in a missing or unwritable folder, a name too long for
    the file system, anything but a regular file, an input, or an existing file
    without ``force``. Returns the path. The commit checks again
    (:class:`Transaction`): a file that appears meanwhile is not replaced."""
    p = Path(path)
    parent = _existing_folder(p, name)
    if not os.access(parent, os.W_OK):
        raise ConfigError(f"{name}: folder {str(parent)!r} is not writable")
    check_name(p, name)
    if os.path.lexists(p) and p.is_dir() and not p.is_symlink():
        raise ConfigError(f"{name}: {str(p)!r} is a folder, expected a file name")
    check_target(p, force=force or current_policy().force, name=name)
    return p


def check_output_dir(path: str | os.PathLike[str], *, name: str = "--out",
                     files: Iterable[str | os.PathLike[str]] = (),
                     force: bool = False) -> Path:
    """A folder for several outputs (the writing :class:`Transaction` creates it if
    its parent exists). ``files``, paths inside it, are checked with
    :func:`check_output_path` when the folder exists already."""
    p = Path(path)
    if p.is_symlink() or (p.exists() and not p.is_dir()):
        raise ConfigError(f"{name}: {str(p)!r} exists and is not a folder")
    check_name(p, name)
    target = p if p.exists() else _existing_folder(p, name)
    if not os.access(target, os.W_OK):
        raise ConfigError(f"{name}: folder {str(target)!r} is not writable")
    if p.exists():
        for f in files:
            check_output_path(f, force=force, name=name)
    return p


#: Temporary and backup files: short names of their own beside the target (a
#: target name of the file system's full length still fits), hidden, and removed on
#: every way out, signals included (the command line turns SIGTERM and SIGHUP into
#: exceptions).
_TMP_PREFIX = ".sp-"


def _temporary(target: Path, suffix: str = ".tmp") -> Path:
    """An empty temporary file beside ``target``, with the permissions a plain
    ``open`` would give (mkstemp makes it 0600)."""
    fd, tmp = tempfile.mkstemp(prefix=_TMP_PREFIX, suffix=suffix, dir=target.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    return Path(tmp)


def _place(tmp: Path, target: Path) -> None:
    """Move ``tmp`` to ``target`` only if ``target`` does not exist: a hard link,
    which fails if the name is taken (atomic), then the temporary name removed.
    Where the file system has no hard links, a rename after a check."""
    try:
        os.link(tmp, target)
    except FileExistsError:
        raise
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EMLINK, errno.EXDEV):
            raise
        if os.path.lexists(target):
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(target)) from None
        os.rename(tmp, target)
        return
    tmp.unlink()


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], *, name: str = "--out") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; commit it onto ``path`` (by the rules
    of :class:`Transaction`) only if the block succeeds, remove it otherwise."""
    with Transaction() as tx:
        yield tx.path(path, name=name)


class Transaction:
    """Several output files written to temporary files and committed together: all
    or nothing.

    ``path(final)`` hands out a temporary path beside ``final``; leaving the block
    (or ``commit()``) puts every file in place:

    * a target that exists at commit time is replaced only with ``force`` (from the
      current :func:`policy`, or given here) and only if it is a regular file; without
      ``force``, a file that appeared during the run is not replaced (the check is
      the hard link that commits the file, not a look at the start);
    * if any file cannot be committed, the ones already committed are undone and the
      files they replaced are restored (kept as hard links until the end);
    * every temporary file is synced to the disk (:func:`sync`) before any is put in
      place: a write error that a file system reports late fails the commit, the old
      files untouched;
    * no output may be one of the policy's input files;
    * an exception in the block (KeyboardInterrupt and the command line's SIGTERM
      and SIGHUP included) removes every temporary file; an ``OSError`` while writing
      becomes :class:`~spatial_pendulum.errors.RunFailed` naming the final file.

    A missing folder of an output (whose parent exists, see
    :func:`check_output_dir`) is created, and removed again on rollback. Asking twice
    for the same final path is refused.
    """

    def __init__(self, *, force: bool | None = None) -> None:
        pol = current_policy()
        self._policy = pol
        self._force = pol.force if force is None else bool(force)
        self._pending: list[tuple[Path, Path, str]] = []
        self._created: list[Path] = []

    def path(self, final: str | os.PathLike[str], *, name: str = "--out") -> Path:
        target = Path(final)
        key = os.path.abspath(target)
        if any(os.path.abspath(t) == key for _, t, _ in self._pending):
            self.rollback()
            raise ConfigError(
                f"output files must have distinct names, got {str(target)!r} twice (is the "
                "output named like its metadata file, with suffix .json?)"
            )
        try:
            check_target(target, force=self._force, name=name, pol=self._policy)
            missing = []
            folder = target.parent
            while not folder.exists():
                missing.append(folder)
                folder = folder.parent
            for folder in reversed(missing):  # outermost first
                folder.mkdir()
                self._created.append(folder)
            tmp = _temporary(target)
        except ConfigError:
            self.rollback()
            raise
        except OSError as exc:
            self.rollback()
            raise _write_failed(target, exc) from exc
        self._pending.append((tmp, target, name))
        return tmp

    def commit(self) -> None:
        done: list[tuple[Path, Path | None]] = []  # (target, backup of what it replaced)
        current = Path("the output")
        try:
            for tmp, target, _ in self._pending:  # on the disk before any is placed
                current = target
                sync(tmp)
            for tmp, target, name in self._pending:
                current = target
                # what kind of file is there now (an existing one without force is
                # refused by the link below, atomically)
                check_target(target, force=True, name=name, pol=self._policy)
                backup = None
                if self._force and os.path.lexists(target):
                    backup = _temporary(target, ".bak")
                    backup.unlink()
                    os.link(target, backup)  # the old file, kept until the end
                    os.replace(tmp, target)
                else:
                    try:
                        _place(tmp, target)
                    except FileExistsError:
                        raise ConfigError(
                            f"{name}: {str(target)!r} appeared while the run was going on; "
                            "not replaced (pass --force to overwrite it); no output written"
                        ) from None
                done.append((target, backup))
        except BaseException as exc:
            for target, backup in reversed(done):  # undo: restore what was there
                with contextlib.suppress(OSError):
                    if backup is not None:
                        os.replace(backup, target)
                    else:
                        target.unlink()
            self.rollback()
            if isinstance(exc, OSError):
                raise _write_failed(current, exc) from exc
            raise
        for target, backup in done:
            self._policy.committed.append(target)
            if backup is not None:
                with contextlib.suppress(OSError):
                    backup.unlink()
        self._pending.clear()
        self._created.clear()

    def rollback(self) -> None:
        for tmp, _, _ in self._pending:
            with contextlib.suppress(OSError):
                tmp.unlink()
        self._pending.clear()
        for folder in reversed(self._created):
            with contextlib.suppress(OSError):  # only if still empty
                folder.rmdir()
        self._created.clear()

    def __enter__(self) -> Transaction:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
            return
        # name the final file, not its temporary stand-in
        names = {os.path.abspath(tmp): target for tmp, target, _ in self._pending}
        self.rollback()
        if isinstance(exc, OSError):
            failed = exc.filename if isinstance(exc.filename, str) else None
            target = names.get(os.path.abspath(failed), Path(failed)) if failed else None
            if target is None and len(names) == 1:
                target = next(iter(names.values()))
            raise _write_failed(target or Path("the output"), exc) from exc


def _reason(exc: BaseException) -> str:
    """An exception's text on one line (HDF5's and MuJoCo's carry newlines)."""
    text = (exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)) or \
        type(exc).__name__
    return " ".join(text.split())


def _write_failed(target: Path, exc: BaseException) -> RunFailed:
    return RunFailed(f"writing {str(target)!r} failed: {_reason(exc)}; no output written")


def input_hash(payload: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of the inputs (parameters, initial state, solver)."""
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


#: The software whose versions decide the bits of a result (``metadata()["versions"]``).
VERSIONED = ("numpy", "numba", "llvmlite", "scipy")


def versions() -> dict[str, str]:
    """Return the versions of Python and of the libraries that decide the numbers.

    Read from the installed distributions' metadata (nothing is imported): the
    same for every output of one installation, so that identical inputs and
    versions still give identical bytes.

    Returns
    -------
    dict
        ``{"python": ..., "numpy": ..., "numba": ..., "llvmlite": ..., "scipy": ...}``;
        a library that is not installed is ``"not installed"``.
    """
    import platform
    from importlib import metadata as md

    out = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = "not installed"
    return out


def metadata(inputs: Mapping[str, Any], extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Return the metadata block of every output.

    Parameters
    ----------
    inputs : Mapping
        Everything that determines the output, as plain data.
    extra : Mapping, optional
        More keys (method, settings, summary...), added last.

    Returns
    -------
    dict
        ``package``, ``version``, ``versions`` (:func:`versions`), ``inputs`` and
        ``input_sha256`` (:func:`input_hash`), then ``extra``.
    """
    meta: dict[str, Any] = {
        "package": "spatial-pendulum",
        "version": __version__,
        "versions": versions(),
        "inputs": dict(inputs),
        "input_sha256": input_hash(inputs),
    }
    if extra:
        meta.update(extra)
    return meta


def png_metadata(meta: Mapping[str, Any]) -> dict[str, str]:
    """Text chunks for a PNG (matplotlib ``savefig(metadata=...)``): the package and
    version as ``Software``, the metadata block as JSON in ``Description``."""
    return {
        "Software": f"spatial-pendulum {__version__}",
        "Description": json.dumps(meta, sort_keys=True, default=str),
    }


def write_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> None:
    """JSON with NaN and infinities as null (JSON has none), written and synced; an
    error names the file."""
    text = json.dumps(_finite(data), indent=2, sort_keys=False, allow_nan=False) + "\n"
    write_bytes(path, text.encode("utf-8"))


def write_bytes(path: str | os.PathLike[str], data: bytes | memoryview) -> None:
    """``data`` written and synced (an error of the disk comes here, not after the
    commit); an error names the file."""
    p = Path(path)
    try:
        with p.open("wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        if not exc.filename:
            raise OSError(exc.errno, exc.strerror or str(exc), str(p)) from exc
        raise


#: Errors of ``fsync`` that say a file system has nothing to sync, not a failed write.
_NO_SYNC = (errno.EINVAL, errno.ENOTSUP, errno.EROFS)


def sync(path: str | os.PathLike[str]) -> None:
    """Flush what was written to ``path`` (by any writer: matplotlib, Pillow, ffmpeg,
    HDF5) to the disk, so that an error the disk reports late (quota, NFS, delayed
    allocation) is a failed write before the file is committed; an error names the
    file."""
    try:
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError as exc:
        if exc.errno in _NO_SYNC:
            return
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc


def _finite(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def check_netcdf_backend() -> None:
    """Raise a one-line :class:`ConfigError` unless NetCDF-4 can be written (h5netcdf
    and h5py importable); a command can call it before a long run."""
    for module in ("h5netcdf", "h5py"):
        try:
            __import__(module)
        except ImportError as exc:
            raise ConfigError(
                f"--format netcdf needs the {module} package, got ImportError: {exc}; "
                f"install it (pip install {module}) or use --format csv"
            ) from None


def write_netcdf(path: str | os.PathLike[str], dataset: Any) -> None:
    """An ``xarray.Dataset`` as NetCDF-4 through h5netcdf, which needs h5py: a
    missing package is a one-line :class:`ConfigError`, not a traceback.

    HDF5 builds the file in memory and :func:`write_bytes` writes it: HDF5 never
    meets a failing disk. (Given the path, a full disk made HDF5's close fail,
    and h5netcdf closed the half-closed file again when it was collected, in
    h5py: a segmentation fault, exit 139, after the command's message.) An xarray
    without in-memory NetCDF-4 (before 2025) writes to the path, after a check
    that the disk has room for the data and a margin."""
    check_netcdf_backend()
    image = _netcdf_image(dataset)
    if image is not None:
        write_bytes(path, image)
        return
    p = Path(path)
    need = int(dataset.nbytes) + _NETCDF_MARGIN_BYTES
    st = os.statvfs(p.parent if str(p.parent) else ".")
    if st.f_bavail * st.f_frsize < need:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(p))
    dataset.to_netcdf(p, engine="h5netcdf")


#: Room beyond a dataset's bytes that HDF5's structures may take on the disk.
_NETCDF_MARGIN_BYTES = 4 << 20


def _netcdf_image(dataset: Any) -> memoryview | None:
    """The NetCDF-4 file of ``dataset`` in memory, or None where xarray cannot make
    one. Dask's scheduler is set to the synchronous one meanwhile: with a
    ``distributed`` client as the default, xarray took a cluster lock named by
    the in-memory target, which no lock can be named by (the data are in memory:
    no scheduler is needed)."""
    import dask

    with dask.config.set(scheduler="synchronous"):
        try:
            return dataset.to_netcdf(engine="h5netcdf")
        except ValueError as exc:
            if "invalid engine" in str(exc):  # xarray < 2025: scipy's netCDF-3 only
                return None
            raise


def write_csv(path: str | os.PathLike[str],
              columns: Mapping[str, Sequence[float] | np.ndarray]) -> None:
    """CSV with a header row and full-precision floats (repr: round-trip exact),
    written by the streaming writer in blocks (memory bounded by a block)."""
    import numpy as np

    from spatial_pendulum.io.stream import CsvAppender

    names = list(columns)
    arrays = {n: np.asarray(columns[n], dtype=np.float64) for n in names}
    rows = len(arrays[names[0]]) if names else 0
    writer = CsvAppender(Path(path), names)
    try:
        for i in range(0, rows, 1 << 16):
            writer.append({n: a[i:i + (1 << 16)] for n, a in arrays.items()})
        writer.close()
    except BaseException:
        writer.abort()
        raise
