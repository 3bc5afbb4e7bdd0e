"""Where numba's on-disk cache goes, chosen before numba is first imported.

numba (0.68, ``numba.core.caching``) tries, for every function compiled with
``cache=True``, the locators of ``CacheImpl._locator_classes`` in turn:
``NUMBA_CACHE_DIR`` when it is set, the ``__pycache__`` beside the source file,
then its user-wide directory (``$XDG_CACHE_HOME/numba``, else ``~/.cache/numba``).
A locator is usable when ``os.makedirs`` and a temporary file in its directory
succeed. When none is, the decorator raises ``RuntimeError: cannot cache function
...: no locator available for file ...``, so a read-only installation without a
writable home failed on import with a traceback.

:func:`configure` (called by ``spatial_pendulum/__init__.py``, before any module
imports numba) leaves a user's ``NUMBA_CACHE_DIR`` or
``NUMBA_CACHE_LOCATOR_CLASSES`` alone, and a writable package ``__pycache__`` too.
Otherwise it sets ``NUMBA_CACHE_DIR`` to the first writable of
``$XDG_CACHE_HOME/spatial-pendulum/numba``, ``~/.cache/spatial-pendulum/numba`` and
a private ``spatial-pendulum-<uid>/numba`` in the temporary directory
(``$TMPDIR``, ``$TEMP``, ``$TMP``, ``/tmp``, ``/var/tmp``, ``/usr/tmp``; a fresh
directory removed at exit where the per-user one is not safely ours). With none,
numba runs uncached: ``NUMBA_CACHE_LOCATOR_CLASSES`` (numba's documented way to
choose the locators, read by numba 0.68) names :class:`FallbackLocator`, which
numba imports from here when it first builds a cache. It tries numba's own
locators first and, for a function none of them can serve, gives a cache that is
never read or written, so that the functions are compiled in every process. numba
has no switch for such a cache: building the class wraps ``load_overload``,
``save_overload`` and ``flush`` of ``numba.core.caching.Cache`` to skip the caches
of this locator, once, in this mode only. A subprocess inherits the variable, and
its numba fails unless it can import ``spatial_pendulum`` too.

Only the standard library is imported here, and only ``os`` calls run in the usual
case, so that ``import spatial_pendulum`` and ``spatial-pendulum --version`` stay
fast. See docs/errors.md, "A read-only installation".

:func:`kernels_cached` tells, without importing numba, whether the first run will
compile: it looks for numba's index files (``<module>.<function>-<line>.py<XY>.nbi``)
of the main :data:`KERNELS` in the folder numba caches them in, written by this
numba version and not older than their source. The command line then says that it
compiles ("compiling kernels, first run only, about 10 s") before the wait. Each
solver's own kernels are compiled on that solver's first run (they are loaded
lazily), without a notice: a first run of dop853, vern9, a Gauss method or taylor
after installation takes seconds longer.
"""

from __future__ import annotations

import os
import stat
import sys
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # collections.abc costs a millisecond to import
    from collections.abc import Iterable, MutableMapping

#: numba's environment variables that this module reads or sets.
CACHE_DIR = "NUMBA_CACHE_DIR"
LOCATORS = "NUMBA_CACHE_LOCATOR_CLASSES"
#: The locator that numba imports in the uncached mode (see :func:`__getattr__`).
FALLBACK_LOCATOR = f"{__name__}.FallbackLocator"
#: The folder under a cache home (``$XDG_CACHE_HOME``, ``~/.cache``).
SUBDIR = os.path.join("spatial-pendulum", "numba")

#: How :func:`configure` decided: ``"user"`` (the user set ``NUMBA_CACHE_DIR`` or
#: ``NUMBA_CACHE_LOCATOR_CLASSES``), ``"in-tree"`` (the package's ``__pycache__``),
#: ``"xdg"`` (a cache home), ``"temp"`` (the per-user temporary folder),
#: ``"fresh-temp"`` (a new temporary folder removed at exit) or ``"uncached"``.
MODES = ("user", "in-tree", "xdg", "temp", "fresh-temp", "uncached")


class Choice:
    """A mode of :data:`MODES` and the cache folder (None when uncached). A plain
    class: a NamedTuple would cost a millisecond on every import."""

    __slots__ = ("mode", "path")

    def __init__(self, mode: str, path: str | None) -> None:
        self.mode = mode
        self.path = path

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Choice) and (self.mode, self.path) == (other.mode, other.path)

    def __hash__(self) -> int:
        return hash((self.mode, self.path))

    def __repr__(self) -> str:
        return f"Choice(mode={self.mode!r}, path={self.path!r})"


#: The decision of the call made on import of the package.
CHOICE: Choice | None = None


def _writable(path: str) -> bool:
    """Whether files can be created in ``path`` (made if missing), as numba checks it."""
    try:
        os.makedirs(path, exist_ok=True)
        probe = os.path.join(path, f".spatial-pendulum-probe-{os.getpid()}")
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError:
        return False
    os.close(fd)
    try:
        os.unlink(probe)
    except OSError:
        pass
    return True


def _cache_homes(environ: MutableMapping[str, str]) -> list[str]:
    """``$XDG_CACHE_HOME`` (absolute, as the XDG spec requires) and ``~/.cache``."""
    homes = []
    xdg = environ.get("XDG_CACHE_HOME", "")
    if os.path.isabs(xdg):
        homes.append(xdg)
    home = environ.get("HOME") or os.path.expanduser("~")
    if os.path.isabs(home):
        homes.append(os.path.join(home, ".cache"))
    return list(dict.fromkeys(homes))


def temp_roots(environ: MutableMapping[str, str]) -> list[str]:
    """The temporary folders that :mod:`tempfile` would try, without the current one."""
    roots = [environ[name] for name in ("TMPDIR", "TEMP", "TMP") if environ.get(name)]
    if os.name == "nt":  # pragma: no cover - the __pycache__ is writable there
        roots += [os.path.expandvars(r"%LOCALAPPDATA%\Temp"), r"C:\TEMP", r"C:\TMP"]
    else:
        roots += ["/tmp", "/var/tmp", "/usr/tmp"]
    return list(dict.fromkeys(os.path.abspath(r) for r in roots))


def _user() -> str:
    if hasattr(os, "getuid"):
        return str(os.getuid())
    return os.environ.get("USERNAME", "user")  # pragma: no cover - Windows


def _ours(path: str) -> bool:
    """A real folder (no link) owned by this user that nobody else can write to:
    numba's cache files are pickles, so another user's files must never be loaded."""
    try:
        st = os.lstat(path)
    except OSError:
        return False
    owner = os.getuid() if hasattr(os, "getuid") else st.st_uid
    return stat.S_ISDIR(st.st_mode) and st.st_uid == owner and not st.st_mode & 0o022


def _in_temp(roots: Iterable[str]) -> Choice | None:
    """The per-user folder in the first writable temporary folder, or a fresh one
    there (removed at exit) where the per-user folder is not safely ours."""
    for root in roots:
        if not os.path.isdir(root) or not _writable(root):
            continue
        top = os.path.join(root, f"spatial-pendulum-{_user()}")
        try:
            os.mkdir(top, 0o700)
        except FileExistsError:
            pass
        except OSError:
            continue
        path = os.path.join(top, "numba")
        if _ours(top) and _writable(path):
            return Choice("temp", path)
        fresh = _fresh(root)
        if fresh is not None:
            return Choice("fresh-temp", fresh)
    return None


def _fresh(root: str) -> str | None:
    import atexit
    import shutil
    import tempfile

    try:
        path = tempfile.mkdtemp(prefix="spatial-pendulum-numba-", dir=root)
    except OSError:
        return None
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    return path


def choose(environ: MutableMapping[str, str], package_dir: str,
           roots: Iterable[str] | None = None) -> Choice:
    """Where numba should cache, for this environment and package folder.

    Creates the chosen folder; changes nothing else (see :func:`configure`)."""
    if environ.get(LOCATORS):
        return Choice("user", environ.get(CACHE_DIR) or None)
    if environ.get(CACHE_DIR):
        return Choice("user", environ[CACHE_DIR])
    pycache = os.path.join(package_dir, "__pycache__")
    if _writable(pycache):
        return Choice("in-tree", pycache)
    for home in _cache_homes(environ):
        path = os.path.join(home, SUBDIR)
        if _writable(path):
            return Choice("xdg", path)
    in_temp = _in_temp(temp_roots(environ) if roots is None else roots)
    if in_temp is not None:
        return in_temp
    return Choice("uncached", None)


def configure(environ: MutableMapping[str, str] | None = None,
              package_dir: str | None = None,
              roots: Iterable[str] | None = None) -> Choice:
    """Choose numba's cache (:func:`choose`) and tell numba through ``environ``
    (``os.environ`` by default, which subprocesses inherit).

    A user's ``NUMBA_CACHE_DIR`` that is not writable is kept (numba then tries its
    own fallbacks), with :class:`FallbackLocator` as the last resort."""
    global CHOICE
    env = os.environ if environ is None else environ
    choice = choose(env, package_dir or os.path.dirname(os.path.abspath(__file__)), roots)
    changed = True
    if choice.mode in ("xdg", "temp", "fresh-temp"):
        assert choice.path is not None
        env[CACHE_DIR] = choice.path
    elif choice.mode == "uncached" or (
            choice.mode == "user" and not env.get(LOCATORS)
            and choice.path is not None and not _writable(choice.path)):
        env[LOCATORS] = FALLBACK_LOCATOR
    else:
        changed = False
    if environ is None:
        CHOICE = choice
        numba_config = sys.modules.get("numba.core.config")
        if changed and numba_config is not None:
            numba_config.reload_config()  # numba was imported first: read the change
    return choice


#: The kernels compiled on the first run of any command, as (module file relative to
#: the package, function name): when their cache is warm, so is the installation's.
#: The compiled equations only: each solver's kernels are loaded on the first run of
#: that solver (``integrate.integrator``), so a run of one solver would leave those of
#: the others cold, and the notice would come back on every run of it.
KERNELS = (
    ("model/_equations.py", "rhs"),
)


def cache_folder(source: str, choice: Choice) -> str | None:
    """Return the folder in which numba caches the functions of ``source``.

    Parameters
    ----------
    source : str
        A module file of the package.
    choice : Choice
        The decision of :func:`configure`.

    Returns
    -------
    str or None
        The ``__pycache__`` beside ``source`` (mode ``"in-tree"``), or the folder
        that numba's ``UserProvidedCacheLocator`` derives from ``NUMBA_CACHE_DIR``
        (the source folder's name and the SHA-1 of its path); None where numba runs
        uncached or a user's locator classes decide.
    """
    if choice.mode == "in-tree":
        return os.path.join(os.path.dirname(os.path.abspath(source)), "__pycache__")
    if choice.mode == "uncached" or choice.path is None or os.environ.get(LOCATORS):
        return None
    import hashlib

    folder = os.path.dirname(os.path.abspath(source))
    digest = hashlib.sha1(folder.encode()).hexdigest()
    return os.path.join(choice.path, f"{os.path.basename(folder)}_{digest}")


def _numba_version() -> str | None:
    from importlib import metadata

    try:
        return metadata.version("numba")
    except metadata.PackageNotFoundError:
        return None


def _index_is_fresh(index: str, source_mtime: float, version: str | None) -> bool:
    """Whether numba would use this index: not older than the source, same numba."""
    import pickle

    try:
        if os.stat(index).st_mtime < source_mtime:
            return False
        with open(index, "rb") as fh:
            written_by = pickle.load(fh)  # numba writes its version first, a str
    except (OSError, EOFError, pickle.UnpicklingError, ValueError):
        return False
    return version is None or written_by == version


def kernels_cached(choice: Choice | None = None, package_dir: str | None = None,
                   kernels: Iterable[tuple[str, str]] = KERNELS) -> bool | None:
    """Tell whether numba's on-disk cache holds the compiled kernels.

    A cheap test (a few ``stat`` calls and a short read per kernel; numba is not
    imported): for each kernel, an index file of numba's naming in the folder of
    :func:`cache_folder`, not older than the kernel's source file and written by the
    installed numba.

    Parameters
    ----------
    choice : Choice, optional
        The cache decision; by default :data:`CHOICE`, the one made on import.
    package_dir : str, optional
        The package folder; by default this module's.
    kernels : iterable of (str, str)
        (module file relative to the package, function name); :data:`KERNELS`.

    Returns
    -------
    bool or None
        True when every kernel is cached, False when one is not (the next run
        compiles it), None when it cannot be told (no decision made yet, or the
        user's own locator classes).
    """
    choice = CHOICE if choice is None else choice
    if choice is None:
        return None
    if choice.mode == "uncached":
        return False
    package_dir = package_dir or os.path.dirname(os.path.abspath(__file__))
    tag = f"py{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}"
    version = _numba_version()
    for relative, name in kernels:
        source = os.path.join(package_dir, *relative.split("/"))
        folder = cache_folder(source, choice)
        if folder is None:
            return None
        stem = os.path.splitext(os.path.basename(source))[0]
        prefix, suffix = f"{stem}.{name}-", f".{tag}.nbi"
        try:
            mtime = os.stat(source).st_mtime
            names = os.listdir(folder)
        except OSError:
            return False
        if not any(n.startswith(prefix) and n.endswith(suffix)
                   and n[len(prefix):-len(suffix)].isdigit()
                   and _index_is_fresh(os.path.join(folder, n), mtime, version)
                   for n in names):
            return False
    return True


def _fallback_locator() -> type:
    """numba's own locators first; then a stand-in whose cache is never used."""
    import functools

    from numba.core import caching

    class FallbackLocator(caching._CacheLocator):
        """For a function that no numba locator can serve (nothing is writable):
        a cache that is never read or written, so that the function is compiled
        in every process instead of failing."""

        def __init__(self, py_func: Any, py_file: str) -> None:
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            numba_locators: list[Any] = caching.CacheImpl._locator_classes
            for locator in numba_locators:
                found = locator.from_function(py_func, py_file)
                if found is not None:
                    return found
            return cls(py_func, py_file)

        def ensure_cache_path(self) -> None:
            pass

        def get_cache_path(self) -> str:
            return os.path.join(os.path.dirname(self._py_file), "__pycache__")

        def get_source_stamp(self) -> Any:
            return None

        def get_disambiguator(self) -> str:
            return str(self._lineno)

    def unused(method: Any) -> Any:
        @functools.wraps(method)
        def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
            if isinstance(self._impl.locator, FallbackLocator):
                return None
            return method(self, *args, **kwargs)
        return wrapper

    for name in ("load_overload", "save_overload", "flush"):
        setattr(caching.Cache, name, unused(getattr(caching.Cache, name)))
    return FallbackLocator


def __getattr__(name: str) -> Any:
    # numba imports ``FALLBACK_LOCATOR`` when it builds its first cache, so numba is
    # loaded by then; the class is built once, on that first request.
    if name == "FallbackLocator":
        cls = _fallback_locator()
        globals()[name] = cls
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
