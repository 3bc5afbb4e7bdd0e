"""The explorer's pool of worker processes: at most one run per worker, at most
``size`` workers (the machine's cores by default), each run stopped from outside
after ``time_limit`` seconds by killing its worker (a thread could not be stopped).

Workers are forked by multiprocessing's forkserver (``spawn`` where there is none),
which imports the package once (:data:`spatial_pendulum.explore.worker.PRELOAD`), so
that a worker killed at the time limit is replaced in a fraction of a second; each
worker runs every method once before it takes runs
(:func:`spatial_pendulum.explore.worker.warm`), so that no run compiles. They are started
when a run needs one and kept while they answer. Everything here runs in the
server's event loop; nothing blocks it but the copy of an answer out of its pipe.
:meth:`Pool.close` kills every worker at once: the server calls it on SIGTERM and
SIGINT, whatever the runs are doing.
"""

from __future__ import annotations

import asyncio
import contextlib
import multiprocessing
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from spatial_pendulum.explore import worker
from spatial_pendulum.explore.worker import encode

#: The default time limit of one run [s].
TIME_LIMIT = 60.0
#: The longest start of a worker [s] (the first ones wait for the forkserver, which
#: imports the package and compiles the kernels of every method, or loads them from
#: numba's cache: seconds, or minutes on a cold cache).
START_LIMIT = 600.0
#: The longest wait for the exit status of a worker whose pipe has closed [s] (it is
#: ending; the status comes in a moment).
EXIT_WAIT = 1.0


#: The most worker processes (``--workers``, and the default of the cores): each run
#: holds a connection of the server, which takes this many at once
#: (``server.MAX_CONNECTIONS``), so a larger number would only fork idle processes.
MAX_WORKERS = 64


def cores() -> int:
    """The cores this process may run on."""
    with contextlib.suppress(AttributeError, OSError):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def default_workers() -> int:
    """The workers of a pool whose size nobody gave: the cores, at most MAX_WORKERS."""
    return min(cores(), MAX_WORKERS)


@dataclass(frozen=True)
class Answer:
    """An HTTP answer: its status and its JSON body."""

    status: int
    body: bytes


def error(status: int, message: str, key: str = "error") -> Answer:
    """``{key: message}`` with ``status``."""
    return Answer(status, encode({key: message}))


def ended(code: int | None) -> str:
    """The message of a worker that ended without an answer, with its exit status:
    ``code`` (multiprocessing's ``exitcode``: ``-N`` for signal ``N``), or None when
    none is known (it is not said: never "exit code None")."""
    import signal

    said = "the run's worker process ended without an answer"
    if code is None:
        return said
    if code < 0:
        try:
            return f"{said} (killed by {signal.Signals(-code).name})"
        except ValueError:
            return f"{said} (killed by signal {-code})"
    return f"{said} (exit code {code})"


class _Gone(Exception):
    """The worker ended without an answer (killed, crashed, or the pool closed)."""


async def _readable(fd: int) -> None:
    """Until ``fd`` can be read (data, or end of file)."""
    loop = asyncio.get_running_loop()
    ready = loop.create_future()

    def wake() -> None:
        if not ready.done():
            ready.set_result(None)

    loop.add_reader(fd, wake)
    try:
        await ready
    finally:
        loop.remove_reader(fd)


async def _in_thread(fn: Callable[[], None]) -> None:
    """``fn()`` in a daemon thread of its own (one that never holds up the exit)."""
    loop = asyncio.get_running_loop()
    done = loop.create_future()

    def settle(exc: BaseException | None) -> None:
        if not done.done():
            done.set_exception(exc) if exc is not None else done.set_result(None)

    def target() -> None:
        outcome: BaseException | None = None
        try:
            fn()
        except BaseException as exc:  # handed to the loop, raised there
            outcome = exc
        with contextlib.suppress(RuntimeError):  # the loop has closed
            loop.call_soon_threadsafe(settle, outcome)

    threading.Thread(target=target, name="explorer worker start", daemon=True).start()
    await done


class _Worker:
    """One worker process and the parent's end of its pipe."""

    def __init__(self, context: Any):
        self.conn, self._child = context.Pipe()
        self.process = context.Process(target=worker.main, args=(self._child,), daemon=True,
                                       name="spatial-pendulum explore worker")

    def start(self) -> None:
        """Start the process (blocks while the forkserver starts: call it in a thread)."""
        try:
            self.process.start()
        finally:
            self._child.close()

    async def ready(self) -> None:
        await _readable(self.conn.fileno())
        if self._receive() != b"ready":
            raise _Gone("the worker did not say ready")

    def _receive(self) -> bytes:
        try:
            return bytes(self.conn.recv_bytes())
        except (EOFError, OSError) as exc:
            raise _Gone(str(exc)) from None

    async def ask(self, payload: bytes) -> Answer:
        """The worker's answer to one form."""
        try:
            self.conn.send_bytes(payload)
        except OSError as exc:
            raise _Gone(str(exc)) from None
        await _readable(self.conn.fileno())
        status, _, body = self._receive().partition(b"\n")
        return Answer(int(status), body)

    def alive(self) -> bool:
        return self.process.is_alive()

    async def exit_code(self, wait: float = EXIT_WAIT) -> int | None:
        """The process's exit status, waiting at most ``wait`` seconds for it to end
        (on its sentinel, in the loop: nothing blocks); None if it has not."""
        if self.process.exitcode is None:
            with contextlib.suppress(TimeoutError, OSError, ValueError):
                async with asyncio.timeout(wait):
                    await _readable(self.process.sentinel)
        return self.process.exitcode

    def kill(self) -> None:
        """SIGKILL the process (safe in a signal handler, and twice): a run waiting
        on its pipe reads the end of it."""
        with contextlib.suppress(AttributeError, OSError, ValueError):
            self.process.kill()  # AttributeError: not started yet

    def close(self) -> None:
        """Kill the process and close the pipe (no run waits on it any more)."""
        self.kill()
        with contextlib.suppress(OSError):
            self.conn.close()


class Pool:
    """At most ``size`` workers, each run stopped after ``time_limit`` seconds.

    A run holds one of ``size`` slots while it runs (or while its worker starts);
    the others wait for one (:meth:`_enter`). :meth:`close`, from a signal handler,
    kills the workers and wakes every run that waits, through the loop's own pipe.
    """

    def __init__(self, size: int, time_limit: float = TIME_LIMIT,
                 start_limit: float = START_LIMIT):
        self.size = size
        self.time_limit = time_limit
        self.start_limit = start_limit
        methods = multiprocessing.get_all_start_methods()
        self._context = multiprocessing.get_context(
            "forkserver" if "forkserver" in methods else "spawn")
        if "forkserver" in methods:
            self._context.set_forkserver_preload(list(worker.PRELOAD))
        self._busy = 0
        self._idle: list[_Worker] = []
        self._live: set[_Worker] = set()
        self.closed = False
        self._loop: asyncio.AbstractEventLoop | None = None
        self._changed: asyncio.Event | None = None  # a slot freed, or the pool closed

    def _event(self) -> asyncio.Event:
        if self._changed is None:
            self._loop, self._changed = asyncio.get_running_loop(), asyncio.Event()
        return self._changed

    async def _enter(self) -> None:
        """Take a slot, waiting for one; :class:`_Gone` once the pool is closed."""
        changed = self._event()
        while not self.closed and self._busy >= self.size:
            changed.clear()
            await changed.wait()
        if self.closed:
            raise _Gone("the explorer is stopping")
        self._busy += 1

    def _leave(self) -> None:
        self._busy -= 1
        self._event().set()

    async def _unless_closed(self, waited: Any) -> None:
        """``await waited`` (a start), or :class:`_Gone` as soon as the pool closes."""
        changed = self._event()
        task = asyncio.ensure_future(waited)
        while not task.done() and not self.closed:
            changed.clear()
            woken = asyncio.ensure_future(changed.wait())
            try:
                await asyncio.wait([task, woken], return_when=asyncio.FIRST_COMPLETED)
            except BaseException:
                task.cancel()
                raise
            finally:
                woken.cancel()
        if not task.done():
            task.cancel()
            raise _Gone("the explorer is stopping")
        task.result()

    async def run(self, payload: bytes) -> Answer:
        """The answer to one form (JSON bytes) from a worker: the run's, or a one-line
        error (503: no worker free within the time limit, or the server stopping;
        504: the run passed the time limit and was stopped)."""
        try:
            async with asyncio.timeout(self.time_limit):
                await self._enter()
        except _Gone:
            return _stopping()
        except TimeoutError:
            return error(503, f"all {self.size} of the explorer's workers were busy for "
                              f"{self.time_limit:g} s (the time limit of a run); try again")
        try:
            return await self._run_in_slot(payload)
        finally:
            self._leave()

    async def _run_in_slot(self, payload: bytes) -> Answer:
        try:
            w = await self._take()
        except (_Gone, TimeoutError, OSError) as exc:
            if self.closed:
                return _stopping()
            return error(503, f"the explorer could not start a worker process within "
                              f"{self.start_limit:g} s ({exc or type(exc).__name__})")
        try:
            async with asyncio.timeout(self.time_limit):
                answer = await w.ask(payload)
        except TimeoutError:
            self._drop(w)
            return error(504, f"the run took more than the explorer's time limit of "
                              f"{self.time_limit:g} s and was stopped (shorten [solver] t_end, "
                              "raise dt, or use spatial-pendulum simulate)", key="failed")
        except _Gone:
            try:  # its status, read before it is killed here (-9 would be ours)
                code = None if self.closed else await w.exit_code()
            finally:
                self._drop(w)
            if self.closed:
                return _stopping()
            return error(500, ended(code), key="failed")
        except BaseException:  # cancelled: the worker's state is unknown
            self._drop(w)
            raise
        self._idle.append(w)
        return answer

    async def _take(self) -> _Worker:
        """An idle worker, or a new one (the caller holds a slot)."""
        while self._idle:
            w = self._idle.pop()
            if w.alive():
                return w
            self._drop(w)
        w = _Worker(self._context)
        self._live.add(w)
        try:
            async with asyncio.timeout(self.start_limit):
                await self._unless_closed(_in_thread(w.start))
                await self._unless_closed(w.ready())
        except BaseException:
            self._drop(w)
            raise
        return w

    async def prestart(self) -> None:
        """Start one worker ahead of the first run (quietly: a run reports failures)."""
        if self.closed or self._busy or self._idle:
            return
        self._busy += 1
        try:
            self._idle.append(await self._take())
        except (_Gone, TimeoutError, OSError):
            pass
        finally:
            self._leave()

    def _drop(self, w: _Worker) -> None:
        w.close()
        self._live.discard(w)
        with contextlib.suppress(ValueError):
            self._idle.remove(w)

    def close(self) -> None:
        """Kill every worker now and wake every run that waits; later runs answer 503
        (safe in a signal handler: the loop is woken through its own pipe)."""
        self.closed = True
        for w in list(self._live):
            w.kill()
        if self._loop is not None and self._changed is not None:
            with contextlib.suppress(RuntimeError):  # the loop has closed
                self._loop.call_soon_threadsafe(self._changed.set)


def _stopping() -> Answer:
    return error(503, "the explorer is stopping; the run was not finished")
