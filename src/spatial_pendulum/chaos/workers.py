"""The worker processes of the chaos maps: a process pool whose workers never run the
caller's ``__main__``, and the caller's function sent to them by value.

Two things broke a map started from a notebook or a plain script when the workers
were started afresh (forkserver, spawn) and the function pickled by reference:

* a ``build`` defined in a notebook (or in any ``__main__``) is pickled as
  ``__main__.build``, a name a fresh worker cannot import;
* to resolve such names, multiprocessing runs the caller's script again in every
  worker, as ``__mp_main__``: a script without an ``if __name__ == "__main__":``
  guard then calls the map again inside a worker that is still starting, which
  multiprocessing refuses, and the pool breaks.

Here the function is pickled by value with cloudpickle (:func:`by_value`: functions
and classes of ``__main__`` travel with their code and the globals they use, those
of importable modules by reference, as pickle does), so the workers need nothing
of ``__main__``, and the pool's processes are started without it: their
preparation data (what multiprocessing sends a new process before it unpickles
anything, :func:`multiprocessing.spawn.get_preparation_data`) leaves out the main
module, so that the caller's script is never run again. The workers start from a
clean interpreter as before (forkserver by default: safe whatever threads the
caller runs); ``fork`` stays available. cloudpickle is installed with dask, a
dependency of the package.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.context
import pickle
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

from spatial_pendulum.errors import SolverError

__all__ = ["by_value", "context", "loaded", "pool"]

#: The keys of the preparation data that make a new process run the caller's
#: ``__main__`` (a script's path, or the module of ``python -m``).
_MAIN_KEYS = ("init_main_from_path", "init_main_from_name")

_PATCH = threading.Lock()


@contextmanager
def _main_left_out() -> Iterator[None]:
    """While a process of the pool starts (in this thread): its preparation data
    without the main module. Other threads starting processes meanwhile get theirs
    unchanged."""
    from multiprocessing import spawn

    with _PATCH:
        original = spawn.get_preparation_data
        starter = threading.get_ident()

        def preparation_data(*args: Any, **kwargs: Any) -> dict[str, Any]:
            data = original(*args, **kwargs)
            if threading.get_ident() == starter:
                for key in _MAIN_KEYS:
                    data.pop(key, None)
            return data

        spawn.get_preparation_data = preparation_data  # type: ignore[assignment]
        try:
            yield
        finally:
            spawn.get_preparation_data = original  # type: ignore[assignment]


class _SpawnProcess(multiprocessing.context.SpawnProcess):
    """A spawned process that starts without the caller's ``__main__`` (module level:
    the process object is pickled to the new process)."""

    @staticmethod
    def _Popen(process_obj: Any) -> Any:
        with _main_left_out():
            return multiprocessing.context.SpawnProcess._Popen(process_obj)


class _SpawnContext(multiprocessing.context.SpawnContext):
    Process = _SpawnProcess  # type: ignore[assignment]


_CONTEXTS: dict[str, type[Any]] = {"spawn": _SpawnContext}

if hasattr(multiprocessing.context, "ForkServerProcess"):  # POSIX
    class _ForkServerProcess(multiprocessing.context.ForkServerProcess):
        """A process of the fork server that starts without the caller's ``__main__``."""

        @staticmethod
        def _Popen(process_obj: Any) -> Any:
            with _main_left_out():
                return multiprocessing.context.ForkServerProcess._Popen(process_obj)

    class _ForkServerContext(multiprocessing.context.ForkServerContext):
        Process = _ForkServerProcess  # type: ignore[assignment]

    _CONTEXTS["forkserver"] = _ForkServerContext


def context(method: str | None) -> Any:
    """The workers' context: by default forkserver where there is one (workers forked
    from a clean server process: safe whatever threads the caller runs, the default
    of Python 3.14), else spawn; both without the caller's ``__main__``. "fork"
    copies this process (nothing is run again either)."""
    methods = multiprocessing.get_all_start_methods()
    if method is None:
        method = "forkserver" if "forkserver" in methods else "spawn"
    if method not in methods:
        raise SolverError(f"mp_context must be one of {', '.join(methods)}, got {method!r}")
    clean = _CONTEXTS.get(method)
    return multiprocessing.get_context(method) if clean is None else clean()


def pool(workers: int, ctx: Any) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes of the context ``ctx`` (:func:`context`)."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx)


def by_value(fn: Callable[..., Any], name: str = "build") -> bytes:
    """``fn`` pickled with cloudpickle (by value where it lives in ``__main__``), or a
    one-line :class:`SolverError` that says what to do."""
    import cloudpickle

    try:
        return bytes(cloudpickle.dumps(fn))
    except Exception as exc:  # any pickling failure, in one line
        raise SolverError(f"{name} cannot be sent to the worker processes ({type(exc).__name__}: "
                          f"{exc}); make it a function of picklable values, or pass "
                          f"workers=1 to compute in this process") from None


_LOADED: dict[bytes, Any] = {}


def loaded(blob: bytes) -> Any:
    """The function of :func:`by_value` in a worker (unpickled once per worker)."""
    fn = _LOADED.get(blob)
    if fn is None:
        _LOADED.clear()  # one map at a time: keep the last function only
        fn = _LOADED[blob] = pickle.loads(blob)  # our own pickle, of this map
    return fn
