"""The explorer's gate (an ASGI middleware, before any route): what reaches the
application comes from a page of this server, on this machine.

* ``Host`` must name the loopback interface (``127.0.0.1`` or ``localhost``) and the
  server's port: a page of another site whose name was pointed at 127.0.0.1 (DNS
  rebinding) sends its own name and is refused (403).
* ``Origin``, where a browser sends one, must be the server's own
  (``http://127.0.0.1:PORT`` or ``http://localhost:PORT``): another site's page, or
  another local server's, cannot post runs (403).
* A POST must say ``Content-Type: application/json`` (415): a browser sends that
  type across origins only after a preflight, which nothing here answers.
* A body may hold at most ``max_body`` bytes (413): a ``Content-Length`` over it is
  refused before anything is read, and a body without one (chunked) is counted
  while it is read and refused once over, never read whole; a body that has not
  come whole within ``body_seconds`` is refused (408), so that a client that sends
  a byte a minute holds no connection for long.

Every refusal is ``{"error": "..."}``, one line naming the header.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from spatial_pendulum.explore.form import shown
from spatial_pendulum.explore.worker import encode

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

#: The names of the loopback interface that the server answers to.
LOOPBACK_NAMES = ("127.0.0.1", "localhost")
#: The largest body of a request [bytes]: the form is a few kB of text.
MAX_BODY = 64 * 1024
#: The longest time a request's body may take to arrive [s].
BODY_SECONDS = 10.0


class Refused(Exception):
    """A request refused by the gate: its status and one line."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


def header(scope: Scope, name: bytes) -> str | None:
    """The value of the request's header ``name`` (lower case), or None."""
    for key, value in scope.get("headers", ()):
        if key == name:
            return bytes(value).decode("latin-1")
    return None


def check_host(scope: Scope, port: int) -> None:
    """The Host header names this server (see the module's docstring)."""
    host = header(scope, b"host")
    allowed = [f"{name}:{port}" for name in LOOPBACK_NAMES]
    if port == 80:
        allowed += LOOPBACK_NAMES
    if host is None or host.lower() not in allowed:
        raise Refused(403, f"the request's Host must be {' or '.join(allowed[:2])} (the "
                           "explorer answers this machine's pages only), got "
                           f"{'none' if host is None else shown(host)}")


def check_origin(scope: Scope, port: int) -> None:
    """An Origin header, where one came, is this server's."""
    origin = header(scope, b"origin")
    allowed = [f"http://{name}:{port}" for name in LOOPBACK_NAMES]
    if origin is not None and origin.lower() not in allowed:
        raise Refused(403, f"the request's Origin must be {' or '.join(allowed)} (the "
                           f"explorer's own page), got {shown(origin)}")


def check_content_type(scope: Scope) -> None:
    """A POST sends JSON."""
    if scope.get("method") != "POST":
        return
    sent = header(scope, b"content-type")
    media = (sent or "").split(";", 1)[0].strip().lower()
    if media != "application/json":
        raise Refused(415, "the request's Content-Type must be application/json, got "
                           f"{'none' if sent is None else shown(sent)}")


def check_length(scope: Scope, limit: int) -> None:
    """A Content-Length, where one came, is at most ``limit`` bytes (uvicorn's parser
    has refused one that is no number)."""
    sent = (header(scope, b"content-length") or "").strip()
    if sent.isdigit() and int(sent) > limit:
        raise Refused(413, f"the request's body must be at most {limit} bytes, got "
                           f"Content-Length {int(sent)}")


class Guard:
    """The gate around the explorer's application (see the module's docstring)."""

    def __init__(self, app: ASGIApp, max_body: int = MAX_BODY,
                 body_seconds: float = BODY_SECONDS):
        self.app = app
        self.max_body = max_body
        self.body_seconds = body_seconds

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        port = int((scope.get("server") or ("", 80))[1] or 80)
        started = False

        async def tracked_send(message: Message) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            check_host(scope, port)
            check_origin(scope, port)
            check_content_type(scope)
            check_length(scope, self.max_body)
            await self.app(scope, self._counted(receive), tracked_send)
        except Refused as exc:
            if started:  # too late to answer: the connection is closed
                raise
            await refuse(send, exc)

    def _counted(self, receive: Receive) -> Receive:
        """``receive`` that raises :class:`Refused` once the body passes the limit
        (413) or its time (408); once the body is whole, ``receive`` itself."""
        received = 0
        whole = False
        deadline = asyncio.get_running_loop().time() + self.body_seconds

        async def counted() -> Message:
            nonlocal received, whole
            if whole:
                return await receive()
            try:
                async with asyncio.timeout_at(deadline):
                    message = await receive()
            except TimeoutError:
                raise Refused(408, f"the request's body must arrive within "
                                   f"{self.body_seconds:g} s, got {received} bytes") from None
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                whole = not message.get("more_body", False)
                if received > self.max_body:
                    raise Refused(413, f"the request's body must be at most {self.max_body} "
                                       f"bytes, got more")
            return message

        return counted


async def refuse(send: Send, exc: Refused) -> None:
    """Answer ``exc`` as JSON, one line, and close the connection."""
    body = encode({"error": str(exc)})
    await send({"type": "http.response.start", "status": exc.status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close")]})
    await send({"type": "http.response.body", "body": body})
