"""The explorer's server: the application of :mod:`spatial_pendulum.explore.app`
under uvicorn, on 127.0.0.1 only (the loopback interface: nothing outside this
machine reaches it), its runs in a pool of worker processes
(:mod:`spatial_pendulum.explore.pool`).

SIGTERM and SIGINT stop it at once, whatever the runs are doing: the signal kills
every worker (the runs in flight are answered 503), uvicorn closes the connections
(waiting at most :data:`GRACE` seconds for them) and the command exits as every
command does on that signal (143 or 130)."""

from __future__ import annotations

import errno
import socket
from collections.abc import Callable
from typing import Any

from spatial_pendulum.errors import ConfigError, MissingDependency
from spatial_pendulum.explore.pool import MAX_WORKERS

HOST = "127.0.0.1"
DEFAULT_PORT = 8765
#: The longest wait for open connections once the server stops [s].
GRACE = 2
#: The most connections open at once (more get 503 from uvicorn): one for each of
#: the most workers a pool may have (``pool.MAX_WORKERS``, re-exported here).
MAX_CONNECTIONS = MAX_WORKERS
#: The longest a connection may take to send a request's headers [s], timed from
#: its opening (the first request) or from the first byte of a next request after a
#: response (a keep-alive connection): one that is silent or slower is closed, so
#: that idle or slow-headers connections cannot hold the :data:`MAX_CONNECTIONS`
#: (a connection silent after a response is closed by uvicorn's keep-alive limit).
HEADER_TIMEOUT = 5.0
#: Headers of every response the server writes (the application's, its refusals and
#: uvicorn's own 500 and 503): no browser reads a JSON answer as another type.
RESPONSE_HEADERS = (("X-Content-Type-Options", "nosniff"),)


def protocol() -> type:
    """uvicorn's h11 protocol, with :data:`HEADER_TIMEOUT` on every request's headers
    (uvicorn has no limit there: a silent new connection stays open for ever, and on
    a keep-alive connection the first byte of a next request stops its keep-alive
    timer, after which the rest of the headers may trickle for ever)."""
    from uvicorn.protocols.http.h11_impl import H11Protocol

    class HeaderTimeout(H11Protocol):
        def connection_made(self, transport: Any) -> None:
            super().connection_made(transport)
            self._header_timer = self.loop.call_later(HEADER_TIMEOUT, self._drop_silent)
            # the timer of a next request's headers and the cycle it was armed after
            self._next_timer: Any = None
            self._next_after: Any = None

        def _drop_silent(self) -> None:
            if self.cycle is None:  # no request's headers arrived in time
                self.transport.close()

        def data_received(self, data: bytes) -> None:
            cycle = self.cycle
            if (cycle is not None and cycle.response_complete
                    and self._next_after is not cycle):
                # the first bytes after a response: a next request's headers begin
                self._cancel_next()
                self._next_after = cycle
                self._next_timer = self.loop.call_later(
                    HEADER_TIMEOUT, self._drop_slow_next, cycle)
            super().data_received(data)
            if self._next_timer is not None and self.cycle is not self._next_after:
                self._cancel_next()  # its headers came whole: a new cycle runs

        def _drop_slow_next(self, after: Any) -> None:
            self._next_timer = None
            if self.cycle is after and not self.transport.is_closing():
                self.transport.close()  # the next request's headers did not come whole

        def _cancel_next(self) -> None:
            if self._next_timer is not None:
                self._next_timer.cancel()
                self._next_timer = None

        def connection_lost(self, exc: Exception | None) -> None:
            self._header_timer.cancel()
            self._cancel_next()
            super().connection_lost(exc)

    return HeaderTimeout


def check_installed() -> None:
    """The explorer needs the extra ``explore`` (Starlette and uvicorn)."""
    try:
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError:
        raise MissingDependency("the explorer needs the packages starlette and uvicorn: "
                                "pip install 'spatial-pendulum[explore]'") from None


def listen(port: int) -> socket.socket:
    """A listening socket on 127.0.0.1:``port`` (0: any free port); a one-line
    ConfigError when the port is taken or not allowed."""
    if not (isinstance(port, int) and 0 <= port <= 65535):
        raise ConfigError(f"--port must be an integer in 0..65535, got {port!r}")
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((HOST, port))
        sock.listen(64)
    except OSError as exc:
        sock.close()
        why = ("is in use (choose another with --port, or 0 for any free one)"
               if exc.errno == errno.EADDRINUSE else f"cannot be used: {exc.strerror}")
        raise ConfigError(f"--port {port}: {HOST}:{port} {why}") from None
    return sock


def check_limits(time_limit: float, workers: int | None) -> None:
    """``--time-limit`` is a number of seconds > 0, ``--workers`` an integer in
    1..:data:`MAX_WORKERS`."""
    import math

    if not (isinstance(time_limit, int | float) and math.isfinite(time_limit)
            and time_limit > 0):
        raise ConfigError(f"--time-limit must be a number of seconds > 0, got {time_limit!r}")
    if workers is not None and not (isinstance(workers, int) and not isinstance(workers, bool)
                                    and 1 <= workers <= MAX_WORKERS):
        raise ConfigError(f"--workers must be an integer in 1..{MAX_WORKERS}, got {workers!r}")


def make_server(port: int = DEFAULT_PORT, *, time_limit: float | None = None,
                workers: int | None = None) -> tuple[Any, socket.socket, str]:
    """The uvicorn server of the explorer, its listening socket on 127.0.0.1:``port``
    and the page's address (run it with ``server.run(sockets=[sock])``; set
    ``server.should_exit`` to stop it). Runs go to ``workers`` processes (default:
    the cores, at most :data:`MAX_WORKERS`), each stopped after ``time_limit`` seconds (default
    :data:`spatial_pendulum.explore.pool.TIME_LIMIT`)."""
    check_installed()
    import uvicorn

    from spatial_pendulum.explore.app import create_app
    from spatial_pendulum.explore.pool import TIME_LIMIT, Pool, default_workers

    time_limit = TIME_LIMIT if time_limit is None else time_limit
    check_limits(time_limit, workers)
    sock = listen(port)
    url = f"http://{HOST}:{sock.getsockname()[1]}/"
    pool = Pool(default_workers() if workers is None else workers, time_limit)
    config = uvicorn.Config(create_app(pool), log_level="warning", lifespan="on",
                            access_log=False, timeout_graceful_shutdown=GRACE,
                            limit_concurrency=MAX_CONNECTIONS, http=protocol(),
                            headers=list(RESPONSE_HEADERS))

    class Server(uvicorn.Server):
        """uvicorn's server, whose SIGTERM and SIGINT also kill the workers."""

        pool: Any = None

        def handle_exit(self, sig: int, frame: Any) -> None:
            super().handle_exit(sig, frame)
            self.pool.close()

    server = Server(config)
    server.pool = pool
    return server, sock, url


def open_page(url: str, announce: Callable[[str], None] = print) -> None:
    """Open ``url`` in the default web browser where there is a desktop to show it
    (a text-mode browser would take over the terminal that serves the page)."""
    import os
    import sys
    import webbrowser

    desktop = (sys.platform in ("darwin", "win32")
               or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")))
    if not desktop or not webbrowser.open(url):
        announce(f"open {url} in a web browser (no desktop browser to open it here)")


def serve(port: int = DEFAULT_PORT, *, open_browser: bool = False,
          announce: Callable[[str], None] = print, time_limit: float | None = None,
          workers: int | None = None) -> None:
    """Serve the explorer on 127.0.0.1:``port`` until interrupted; ``announce``
    receives the line with the page's address once the socket listens."""
    server, sock, url = make_server(port, time_limit=time_limit, workers=workers)
    announce(f"spatial-pendulum explorer on {url} (Ctrl-C stops it)")
    if open_browser:
        open_page(url, announce)
    try:
        server.run(sockets=[sock])
    finally:
        server.pool.close()
        sock.close()
