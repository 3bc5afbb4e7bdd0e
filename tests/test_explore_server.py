"""The explorer as a server on a shared machine (docs/animation.md, "Security and
limits"): the real command (``python -m spatial_pendulum explore --port 0``) in a
subprocess, asked over HTTP on 127.0.0.1 with http.client, as another page, another
local user or a DNS-rebinding page would ask it.

* only its own page is answered: a foreign Host (DNS rebinding) or Origin gets 403,
  a POST that is not JSON 415, a body over the limit 413, without reading it (the
  server's resident memory stays put);
* no path from the form is opened: a torque table (with a secret file's path) is no
  field of the form, and the answer holds neither the file's text nor anything read;
* a nested or long JSON or field is one line (400), never a 500 or a traceback; each
  limit (body, field, depth, --workers) is taken at its bound and refused one past;
* the page may not be framed, no answer sniffed; a request's headers (the first on a
  connection, or a next one on a kept-alive connection) that do not come whole in
  time close the connection;
* a run over the time limit (2 s here) is killed with its worker process (504), two
  slow runs leave a quick third one its worker, and a run beyond the workers waits;
  a worker killed from outside is reported with its signal (500);
* SIGTERM and SIGINT during a run: the server and its workers are gone in seconds.
"""

from __future__ import annotations

import http.client
import json
import os
import re
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("uvicorn")
pytest.importorskip("starlette")

from spatial_pendulum.explore.form import defaults

TIME_LIMIT = 2.0
ERRORS_MD = Path(__file__).resolve().parents[1] / "docs" / "errors.md"


def documented(message: str, port: int | None = None) -> None:
    """docs/errors.md quotes ``message`` (its port as PORT)."""
    quoted = message if port is None else message.replace(str(port), "PORT")
    assert f"`{quoted}`" in ERRORS_MD.read_text(encoding="utf-8"), quoted


class Server:
    """The explorer's process and its port."""

    def __init__(self, *args: str):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "spatial_pendulum", "explore", "--port", "0", *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        ready, _, _ = select.select([self.proc.stdout], [], [], 90)
        line = self.proc.stdout.readline() if ready else ""
        m = re.fullmatch(r"spatial-pendulum explorer on http://127\.0\.0\.1:(\d+)/ "
                         r"\(Ctrl-C stops it\)\n", line)
        if not m:
            self.stop()
            pytest.fail(f"the explorer printed no address: {line!r} {self.proc.stderr.read()}")
        self.port = int(m.group(1))

    @property
    def pid(self) -> int:
        return self.proc.pid

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc.stdout.close()
        self.proc.stderr.close()


@pytest.fixture(scope="module")
def server():
    s = Server("--time-limit", str(TIME_LIMIT), "--workers", "3")
    try:  # a first run: the forkserver has imported the package and warmed its kernels
        status, _ = post(s.port, quick_form(), timeout=120)
        assert status == 200
        yield s
    finally:
        s.stop()


def ask(port: int, method: str = "POST", path: str = "/api/run", body: bytes | None = None,
        headers: dict[str, str] | None = None, host: str | None = None,
        timeout: float = 30) -> tuple[int, bytes]:
    """One request; ``host`` replaces the Host header that http.client writes."""
    status, _, answer = exchange(port, method, path, body, headers, host, timeout)
    return status, answer


def exchange(port: int, method: str = "POST", path: str = "/api/run",
             body: bytes | None = None, headers: dict[str, str] | None = None,
             host: str | None = None, timeout: float = 30
             ) -> tuple[int, http.client.HTTPMessage, bytes]:
    """:func:`ask`, with the response's headers."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        conn.putrequest(method, path, skip_host=host is not None,
                        skip_accept_encoding=True)
        if host is not None:
            conn.putheader("Host", host)
        sent = {"Content-Type": "application/json"} if body is not None else {}
        sent.update(headers or {})
        if body is not None:
            sent.setdefault("Content-Length", str(len(body)))
        for key, value in sent.items():
            conn.putheader(key, value)
        conn.endheaders(body)
        response = conn.getresponse()
        return response.status, response.headers, response.read()
    finally:
        conn.close()


def post(port: int, form, **kw) -> tuple[int, dict]:
    status, body = ask(port, body=json.dumps(form).encode(), **kw)
    return status, json.loads(body)


def one_line_error(status_body: tuple[int, bytes], status: int, key: str = "error") -> str:
    """The message of a refusal: JSON, one key, one line, no traceback."""
    got, body = status_body
    assert got == status, body[:300]
    answer = json.loads(body)
    assert list(answer) == [key], answer
    message = answer[key]
    assert "\n" not in message and "Traceback" not in message and len(message) < 400
    return message


def quick_form() -> dict:
    form = defaults()
    form["solver"]["t_end"] = "1"
    return form


def slow_form() -> dict:
    """1e7 steps of Gauss-8: about a minute, within the explorer's limits on steps."""
    form = defaults()
    form["solver"].update(method="gauss8", dt="1e-5", t_end="100", output_dt="1")
    return form


def rss_kib(pid: int) -> int:
    status = Path(f"/proc/{pid}/status").read_text()
    return int(re.search(r"VmRSS:\s+(\d+) kB", status).group(1))


def descendants(pid: int) -> set[int]:
    """The processes below ``pid`` (children, their children, ...), from /proc."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def alive(pid: int) -> bool:
    """A process that exists and is no zombie."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def cpu_ticks(pid: int) -> int:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0
    return int(fields[11]) + int(fields[12])


def in_thread(fn, *args) -> tuple[threading.Thread, dict]:
    """``fn(*args)`` in a thread; its result and end time land in the dict."""
    out: dict = {}

    def target():
        try:
            out["result"] = fn(*args)
        except Exception as exc:  # the connection closed under it
            out["result"] = exc
        out["ended"] = time.monotonic()

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    return thread, out


# ------------------------------------------------------------------ the gate
def test_the_page_itself_is_answered(server):
    status, page = ask(server.port, "GET", "/")
    assert status == 200 and b"spatial-pendulum explorer" in page
    own = {"Origin": f"http://127.0.0.1:{server.port}"}
    status, data = post(server.port, quick_form(), headers=own)
    assert status == 200 and data["summary"]["samples"] == 101
    status, data = post(server.port, quick_form(), host=f"localhost:{server.port}",
                        headers={"Origin": f"http://localhost:{server.port}",
                                 "Content-Type": "application/json; charset=utf-8"})
    assert status == 200 and len(data["t"]) == 101


def test_a_foreign_origin_or_host_is_refused(server):
    port = server.port
    body = json.dumps(quick_form()).encode()
    for origin in ("http://evil.example", f"http://localhost:{port + 1}", "null",
                   f"https://127.0.0.1:{port}"):
        message = one_line_error(ask(port, body=body, headers={"Origin": origin}), 403)
        assert message.startswith("the request's Origin must be "
                                  f"http://127.0.0.1:{port} or http://localhost:{port}")
        assert message.endswith(f"got {origin!r}")
    documented(one_line_error(ask(port, body=body, headers={"Origin": "http://evil.example"}),
                              403), port)
    # DNS rebinding: a name of the attacker's that resolves to 127.0.0.1
    for host in ("evil.example", f"evil.example:{port}", f"127.0.0.1.evil.example:{port}",
                 f"localhost:{port + 1}"):
        for method, path, data in (("GET", "/api/defaults", None), ("GET", "/", None),
                                   ("POST", "/api/run", body)):
            message = one_line_error(ask(port, method, path, data, host=host), 403)
            assert message == (f"the request's Host must be 127.0.0.1:{port} or "
                               f"localhost:{port} (the explorer answers this machine's "
                               f"pages only), got {host!r}")
    documented(one_line_error(ask(port, "GET", "/", host="evil.example"), 403), port)


def test_the_page_cannot_be_framed_and_no_answer_sniffed(server):
    """The page says no frame may show it (CSP frame-ancestors and X-Frame-Options,
    for the browsers without CSP); every answer, the page, JSON and the refusals,
    says nosniff."""
    port = server.port
    status, head, page = exchange(port, "GET", "/")
    assert status == 200 and page.startswith(b"<!DOCTYPE html>")
    assert head.get_all("Content-Security-Policy") == ["frame-ancestors 'none'"]
    assert head.get_all("X-Frame-Options") == ["DENY"]
    assert head.get_all("X-Content-Type-Options") == ["nosniff"]
    body = json.dumps(quick_form()).encode()
    answers = [
        (200, exchange(port, "GET", "/api/defaults")),
        (200, exchange(port, body=body)),
        (400, exchange(port, body=b"not json")),
        (403, exchange(port, "GET", "/", host="evil.example")),
        (403, exchange(port, body=body, headers={"Origin": "http://evil.example"})),
        (404, exchange(port, "GET", "/missing")),
        (405, exchange(port, "GET", "/api/run")),
        (413, exchange(port, body=b"{}", headers={"Content-Length": str(10**9)})),
        (415, exchange(port, body=body, headers={"Content-Type": "text/plain"})),
    ]
    for status, (got, head, answer) in answers:
        assert got == status, answer[:200]
        assert head.get_all("X-Content-Type-Options") == ["nosniff"], status


def test_a_post_must_be_json(server):
    body = json.dumps(quick_form()).encode()
    for ctype in ("text/plain", "application/x-www-form-urlencoded", "multipart/form-data"):
        message = one_line_error(ask(server.port, body=body, headers={"Content-Type": ctype}),
                                 415)
        assert message == f"the request's Content-Type must be application/json, got {ctype!r}"
    documented("the request's Content-Type must be application/json, got 'text/plain'")


def test_a_body_over_the_limit_is_refused_unread(server):
    from spatial_pendulum.explore.guard import MAX_BODY

    before = rss_kib(server.pid)
    started = time.monotonic()
    # a Content-Length of 1 GB: refused on the header, before a byte of the body
    message = one_line_error(ask(server.port, body=b"{}",
                                 headers={"Content-Length": str(10**9)}), 413)
    assert message == (f"the request's body must be at most {MAX_BODY} bytes, got "
                       f"Content-Length {10**9}")
    documented(message)
    # 64 MB chunked (no Content-Length): counted while read, refused once over
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=30)
    sock.sendall(f"POST /api/run HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\n"
                 "Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n"
                 .encode())
    chunk = b"%x\r\n" % (1 << 20) + b"[" * (1 << 20) + b"\r\n"
    try:
        for _ in range(64):
            sock.sendall(chunk)
    except OSError:  # the server answered and closed: what is expected
        pass
    answer = b""
    while True:
        try:
            part = sock.recv(65536)
        except OSError:
            break
        if not part:
            break
        answer += part
    sock.close()
    head, _, body = answer.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 413 "), answer[:300]
    assert json.loads(body) == {"error": f"the request's body must be at most {MAX_BODY} "
                                         "bytes, got more"}
    assert time.monotonic() - started < 10
    grown = rss_kib(server.pid) - before
    assert grown < 16 * 1024, f"the server's memory grew by {grown} KiB"


def padded(form: dict, size: int) -> bytes:
    """The JSON of ``form``, spaces after it (JSON's whitespace) up to ``size`` bytes."""
    body = json.dumps(form).encode()
    assert len(body) < size
    return body + b" " * (size - len(body))


def post_chunked(port: int, body: bytes, parts: int = 4) -> tuple[int, bytes]:
    """``body`` posted in ``parts`` chunks (no Content-Length), on a raw socket."""
    step = -(-len(body) // parts)
    chunks = b"".join(b"%x\r\n" % len(body[i:i + step]) + body[i:i + step] + b"\r\n"
                      for i in range(0, len(body), step))
    with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
        sock.sendall(f"POST /api/run HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
                     "Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n"
                     "Connection: close\r\n\r\n".encode() + chunks + b"0\r\n\r\n")
        answer = b""
        while part := sock.recv(65536):
            answer += part
    head, _, rest = answer.partition(b"\r\n\r\n")
    status = int(head.split(b" ", 2)[1])
    if b"transfer-encoding: chunked" in head.lower():  # the answer's own chunks
        out = b""
        while True:
            size, _, rest = rest.partition(b"\r\n")
            if int(size, 16) == 0:
                break
            out, rest = out + rest[:int(size, 16)], rest[int(size, 16) + 2:]
        rest = out
    return status, rest


def test_a_body_of_max_body_bytes_passes_and_one_more_is_refused(server):
    """MAX_BODY bytes (a form, then spaces) pass the gate and run, by Content-Length
    and chunked; MAX_BODY + 1 bytes get 413 either way (the header's message, or the
    count's)."""
    from spatial_pendulum.explore.guard import MAX_BODY

    at, past = padded(quick_form(), MAX_BODY), padded(quick_form(), MAX_BODY + 1)
    status, raw = ask(server.port, body=at)
    assert status == 200 and json.loads(raw)["summary"]["samples"] == 101
    assert one_line_error(ask(server.port, body=past), 413) == (
        f"the request's body must be at most {MAX_BODY} bytes, got Content-Length "
        f"{MAX_BODY + 1}")
    status, raw = post_chunked(server.port, at)
    assert status == 200 and json.loads(raw)["summary"]["samples"] == 101
    assert one_line_error(post_chunked(server.port, past), 413) == (
        f"the request's body must be at most {MAX_BODY} bytes, got more")


def test_a_field_of_max_field_chars_is_read_and_one_more_is_refused(server):
    """A field of exactly MAX_FIELD_CHARS characters is read (the run's mass is its
    value); one more character: 400 naming the field."""
    from spatial_pendulum.explore.form import MAX_FIELD_CHARS

    form = quick_form()
    form["body1"]["mass"] = "2." + "0" * (MAX_FIELD_CHARS - 2)
    assert len(form["body1"]["mass"]) == MAX_FIELD_CHARS
    status, data = post(server.port, form)
    assert status == 200 and data["inputs"]["body1"]["mass"] == 2.0
    form["body1"]["mass"] += "0"
    message = one_line_error(ask(server.port, body=json.dumps(form).encode()), 400)
    assert message == (f"[body1] mass: a field holds at most {MAX_FIELD_CHARS} "
                       f"characters, got {MAX_FIELD_CHARS + 1}")


def test_json_of_max_json_depth_is_decoded_and_one_level_more_is_refused(server):
    """read_form decodes JSON exactly MAX_JSON_DEPTH deep and refuses one level more
    before decoding it; through the server, the form (sections of fields: that depth)
    runs, and a field sent as an array (one level more) gets the depth's line."""
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.explore.form import MAX_JSON_DEPTH, json_depth, read_form

    nested = "[" * MAX_JSON_DEPTH + "]" * MAX_JSON_DEPTH
    assert json_depth(nested) == MAX_JSON_DEPTH
    assert read_form(nested.encode()) == json.loads(nested)
    deeper = "[" + nested + "]"
    with pytest.raises(ConfigError) as info:
        read_form(deeper.encode())
    expected = ('the request must be JSON (sections of fields, e.g. {"body1": {"mass": '
                '"1.0"}}): ' f'{MAX_JSON_DEPTH} levels deep, got {MAX_JSON_DEPTH + 1}')
    assert str(info.value) == expected
    # brackets inside a field's text are text, not depth
    form = quick_form()
    form["body2"]["inertia"] = "[[0.05, 0.08, 0.08]]"
    assert json_depth(json.dumps(form)) == MAX_JSON_DEPTH
    assert one_line_error(ask(server.port, body=json.dumps(form).encode()), 400) == (
        "[body2] inertia must be a list of 3 numbers [Jx, Jy, Jz], got [[0.05, 0.08, 0.08]]")
    form = quick_form()
    assert json_depth(json.dumps(form)) == MAX_JSON_DEPTH
    assert post(server.port, form)[0] == 200
    form["body1"]["mass"] = ["1.0"]
    assert json_depth(json.dumps(form)) == MAX_JSON_DEPTH + 1
    assert one_line_error(ask(server.port, body=json.dumps(form).encode()), 400) == expected


def test_a_body_that_does_not_arrive_is_refused():
    """The gate alone (no server): a body that stops coming gets 408 at its time,
    one that comes whole passes."""
    import asyncio

    from spatial_pendulum.explore.guard import Guard

    async def app(scope, receive, send):
        more = True
        while more:
            more = (await receive()).get("more_body", False)
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"{}"})

    def exchange(stalls: bool) -> list[dict]:
        sent: list[dict] = []
        parts = [{"type": "http.request", "body": b"{", "more_body": True},
                 {"type": "http.request", "body": b"}", "more_body": False}]

        async def receive():
            if stalls and len(parts) == 1:
                await asyncio.sleep(30)
            return parts.pop(0)

        async def send(message):
            sent.append(message)

        scope = {"type": "http", "method": "POST", "server": ("127.0.0.1", 8765),
                 "headers": [(b"host", b"127.0.0.1:8765"),
                             (b"content-type", b"application/json")]}
        asyncio.run(asyncio.wait_for(Guard(app, body_seconds=0.3)(scope, receive, send), 5))
        return sent

    started = time.monotonic()
    sent = exchange(stalls=True)
    assert 0.3 <= time.monotonic() - started < 2
    assert sent[0]["status"] == 408
    assert json.loads(sent[1]["body"]) == {
        "error": "the request's body must arrive within 0.3 s, got 1 bytes"}
    documented("the request's body must arrive within 10 s, got 1 bytes")
    assert exchange(stalls=False)[0]["status"] == 200


@pytest.mark.parametrize(("argv", "message"), [
    (["--time-limit", "0"], "--time-limit must be a number of seconds > 0, got 0.0"),
    (["--time-limit", "inf"], "--time-limit must be a number of seconds > 0, got inf"),
    (["--workers", "0"], "--workers must be an integer in 1..64, got 0"),
])
def test_the_limits_of_the_command_line(argv, message, capsys):
    from spatial_pendulum.cli.main import EXIT_USAGE, main

    assert main(["explore", "--port", "0", *argv]) == EXIT_USAGE
    assert capsys.readouterr().err == f"spatial-pendulum: error: {message}\n"
    if "0" in argv:
        documented(message)


def test_workers_are_bounded_at_max_workers():
    """--workers is checked at its bound and one past it (before a process is forked:
    the check is the first thing the server does)."""
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.explore.server import MAX_CONNECTIONS, MAX_WORKERS, check_limits

    assert MAX_WORKERS == MAX_CONNECTIONS  # no more runs are ever busy at once
    check_limits(1.0, 1)
    check_limits(1.0, MAX_WORKERS)
    for workers in (0, MAX_WORKERS + 1, 100_000, True, 2.0):
        with pytest.raises(ConfigError) as info:
            check_limits(1.0, workers)
        assert str(info.value) == (f"--workers must be an integer in 1..{MAX_WORKERS}, "
                                   f"got {workers!r}")


def test_too_many_workers_on_the_command_line_exit_2():
    """The real command with --workers MAX_WORKERS + 1: exit 2 with the one line, and
    no server (no address printed on stdout)."""
    from spatial_pendulum.explore.server import MAX_WORKERS

    started = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "spatial_pendulum", "explore", "--port",
                           "0", "--workers", str(MAX_WORKERS + 1)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    message = f"--workers must be an integer in 1..{MAX_WORKERS}, got {MAX_WORKERS + 1}"
    assert done.stderr == f"spatial-pendulum: error: {message}\n"
    assert done.stdout == ""
    assert time.monotonic() - started < 30
    documented(message)


# ------------------------------------------------------------------ the form
def test_no_file_path_is_taken_from_the_form(server, tmp_path):
    secret = tmp_path / "secret.csv"
    secret.write_text("db_user,hunter2-SECRET\n0,1\n")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for path in (secret, Path("/dev/zero"), fifo, tmp_path / "missing.csv"):
        form = quick_form()
        form["torque"] = {"kind": "table", "file": str(path)}
        started = time.monotonic()
        status, raw = ask(server.port, body=json.dumps(form).encode())
        message = one_line_error((status, raw), 400)
        assert time.monotonic() - started < 5
        assert message == ("the explorer's form has no section 'torque'; its sections are "
                           "body1, body2, model, initial, solver (torques, friction, "
                           "control and their files need spatial-pendulum simulate)")
        documented(message)
        assert b"hunter2" not in raw and b"db_user" not in raw and str(path) not in message
    # the keys of a section are the form's too: no Newton options, no step budget
    for key, value in (("newton_rtol", "1e-300"), ("max_iter", "1000000000"),
                       ("max_steps", "1e12")):
        form = quick_form()
        form["solver"].update(method="gauss8", dt="0.01")
        form["solver"][key] = value
        message = one_line_error(ask(server.port, body=json.dumps(form).encode()), 400)
        assert message == (f"[solver] {key!r} is no field of the explorer's form; its fields "
                           "of [solver] are method, t_end, dt, rtol, atol, output_dt")
    form = quick_form()  # every method a file may name is the form's: no other
    form["solver"]["method"] = "euler"
    form["solver"].pop("dt")
    message = one_line_error(ask(server.port, body=json.dumps(form).encode()), 400)
    from spatial_pendulum.integrate import SOLVERS

    assert message == (f"[solver] method must be one of {', '.join(SOLVERS)}, got 'euler'")
    documented(message)


@pytest.mark.parametrize(("body", "expected"), [
    (b"[" * 5000, "the request must be JSON (sections of fields, e.g. "
                  '{"body1": {"mass": "1.0"}}): 2 levels deep, got 5000'),
    (b'{"body1": {"mass": ' + b"9" * 5000 + b"}}",
     '[body1] mass: the form sends text (a JSON string), got Infinity'),
    (b'{"body1": {"mass": "' + b"9" * 5000 + b'"}}',
     "[body1] mass: a field holds at most 200 characters, got 5000"),
    (b'{"body2": {"inertia": "' + b"[" * 5000 + b"1" + b"]" * 5000 + b'"}}',
     "[body2] inertia: a field holds at most 200 characters, got 10001"),
    (json.dumps({**defaults(), "body1": {**defaults()["body1"], "mass": "[[[[[[1]]]]]]"}}
                ).encode(),
     "[body1] mass must be a number, got [[[[[[1]]]]]] (list); expressions are not evaluated"),
    (b"\xff\xfe", 'the request must be JSON (sections of fields, e.g. {"body1": {"mass": '
                  '"1.0"}}) in UTF-8, got byte 0xff at offset 0'),
])
def test_nested_or_long_input_is_one_line(server, body, expected):
    started = time.monotonic()
    assert one_line_error(ask(server.port, body=body), 400) == expected
    assert time.monotonic() - started < 5
    if expected.startswith(("the request", "[body1] mass: ")):
        documented(expected)


# ------------------------------------------------------------------ the runs
def test_a_run_over_the_time_limit_is_killed(server):
    started = time.monotonic()
    thread, out = in_thread(post, server.port, slow_form())
    time.sleep(0.8)
    ticks = {pid: cpu_ticks(pid) for pid in descendants(server.pid)}
    time.sleep(0.6)
    busy = max(ticks, key=lambda pid: cpu_ticks(pid) - ticks[pid])
    thread.join(timeout=TIME_LIMIT + 8)
    assert not thread.is_alive(), "no answer within the time limit and 8 s"
    status, answer = out["result"]
    assert status == 504
    assert answer == {"failed": f"the run took more than the explorer's time limit of "
                                f"{TIME_LIMIT:g} s and was stopped (shorten [solver] t_end, "
                                "raise dt, or use spatial-pendulum simulate)"}
    assert TIME_LIMIT <= out["ended"] - started < TIME_LIMIT + 4
    documented(answer["failed"])
    deadline = time.monotonic() + 3
    while alive(busy) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive(busy), f"the worker {busy} of the stopped run is still alive"
    # the pool goes on: the next run gets a worker
    status, data = post(server.port, quick_form())
    assert status == 200 and data["summary"]["samples"] == 101


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_worker_killed_from_outside_is_reported_with_its_signal(server, sig):
    """A worker killed by another process mid-run (here SIGKILL or SIGTERM): the
    run's answer is 500 naming that signal (the worker's own status, read before
    the pool kills it: never "exit code None", nor the pool's own SIGKILL), and the
    next run gets a worker."""
    thread, out = in_thread(post, server.port, slow_form())
    deadline = time.monotonic() + TIME_LIMIT / 2
    ticks = {pid: cpu_ticks(pid) for pid in grandchildren(server.pid)}
    busy = None
    while busy is None and time.monotonic() < deadline:  # the worker that computes
        time.sleep(0.1)
        grown = {pid: cpu_ticks(pid) - ticks.get(pid, cpu_ticks(pid))
                 for pid in grandchildren(server.pid)}
        busy = next((pid for pid, n in grown.items() if n >= 5), None)
    assert busy is not None, "no worker computed the run"
    os.kill(busy, sig)
    thread.join(timeout=TIME_LIMIT + 8)
    status, answer = out["result"]
    assert (status, answer) == (500, {
        "failed": f"the run's worker process ended without an answer (killed by "
                  f"{signal.Signals(sig).name})"})
    if sig == signal.SIGKILL:
        documented(answer["failed"])
    status, data = post(server.port, quick_form())
    assert status == 200 and data["summary"]["samples"] == 101


def test_the_message_of_a_worker_gone_names_its_status_when_known():
    """pool.ended: a signal by its name, an exit code as a number, and no status
    said when none is known; _Worker.exit_code waits on the process's sentinel for
    the status (an unjoined process: the status comes a moment after its pipe)."""
    import asyncio
    from types import SimpleNamespace

    from spatial_pendulum.explore.pool import _Worker, ended

    said = "the run's worker process ended without an answer"
    assert ended(None) == said
    assert ended(-signal.SIGKILL) == f"{said} (killed by SIGKILL)"
    assert ended(3) == f"{said} (exit code 3)"
    assert ended(-200) == f"{said} (killed by signal 200)"

    class Ending:
        """A process whose status is known once its sentinel is readable."""

        def __init__(self, after: float | None):
            self.sentinel, self._w = os.pipe()
            self.code: int | None = None
            if after is not None:
                threading.Timer(after, self.end).start()

        def end(self) -> None:
            self.code = -signal.SIGTERM
            os.close(self._w)

        @property
        def exitcode(self) -> int | None:
            ready, _, _ = select.select([self.sentinel], [], [], 0)
            return self.code if ready else None

    ending, running = Ending(after=0.3), Ending(after=None)
    try:
        assert ending.exitcode is None  # what the pool read before: None
        started = time.monotonic()
        code = asyncio.run(_Worker.exit_code(SimpleNamespace(process=ending)))
        assert code == -signal.SIGTERM and 0.2 < time.monotonic() - started < 1
        started = time.monotonic()
        code = asyncio.run(_Worker.exit_code(SimpleNamespace(process=running), wait=0.2))
        assert code is None and 0.15 < time.monotonic() - started < 1
    finally:
        for p in (ending, running):
            os.close(p.sentinel)
        os.close(running._w)


@pytest.mark.slow
def test_slow_runs_leave_a_quick_one_its_worker(server):
    """Three workers: two slow runs and a quick one go side by side; a fourth run,
    beyond the workers, waits for a worker to be free."""
    primed = [in_thread(post, server.port, quick_form()) for _ in range(3)]  # 3 workers up
    for thread, out in primed:
        thread.join(timeout=60)
        assert out["result"][0] == 200
    started = time.monotonic()
    slow = [in_thread(post, server.port, slow_form()) for _ in range(2)]
    time.sleep(0.5)
    status, data = post(server.port, quick_form())
    quick_done = time.monotonic()
    assert status == 200 and data["summary"]["samples"] == 101
    assert quick_done - started < TIME_LIMIT, "the quick run waited for the slow ones"
    assert all("ended" not in out for _, out in slow)
    for thread, out in slow:
        thread.join(timeout=TIME_LIMIT + 8)
        assert out["result"][0] == 504
    # three slow runs take every worker: a fourth waits until one is stopped
    started = time.monotonic()
    slow = [in_thread(post, server.port, slow_form()) for _ in range(3)]
    time.sleep(0.5)
    status, data = post(server.port, quick_form())
    assert status == 200
    assert time.monotonic() - started >= TIME_LIMIT, "a fourth run found a fourth worker"
    for thread, out in slow:
        thread.join(timeout=TIME_LIMIT + 8)
        assert out["result"][0] == 504
    assert len([p for p in descendants(server.pid) if alive(p)]) <= 3 + 3  # workers,
    # their forkserver and multiprocessing's resource tracker (and a spare)


# ------------------------------------------------------------------ stopping
def grandchildren(pid: int) -> set[int]:
    """The workers: the processes below the server's children (the forkserver's)."""
    below = descendants(pid)
    return {p for p in below if p not in descendants_1(pid)}


def descendants_1(pid: int) -> set[int]:
    return {p for p in descendants(pid) if _parent(p) == pid}


def _parent(pid: int) -> int:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except OSError:
        return 0


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "code", "said", "phase"), [
    (signal.SIGTERM, 128 + signal.SIGTERM, "stopped by SIGTERM; no output written", "run"),
    (signal.SIGINT, 130, "interrupted; no output written", "run"),
    (signal.SIGTERM, 128 + signal.SIGTERM, "stopped by SIGTERM; no output written", "start"),
])
def test_a_signal_stops_the_server_and_its_workers(sig, code, said, phase):
    """During a run (a worker computing), or while the first workers start (the
    forkserver still importing the package): the server exits at once."""
    s = Server("--time-limit", "60", "--workers", "2")
    try:
        thread, out = in_thread(post, s.port, slow_form())
        deadline = time.monotonic() + 30
        if phase == "run":  # until a worker has computed for 0.3 s
            while time.monotonic() < deadline and not any(
                    cpu_ticks(p) > 30 for p in grandchildren(s.pid)):
                time.sleep(0.1)
            assert grandchildren(s.pid), "no worker process"
        else:
            time.sleep(0.3)
        below = descendants(s.pid)
        sent = time.monotonic()
        s.proc.send_signal(sig)
        assert s.proc.wait(timeout=10) == code
        took = time.monotonic() - sent
        assert took < 3, f"the server took {took:.1f} s to exit"
        err = s.proc.stderr.read()
        assert "Traceback" not in err and "ERROR" not in err, err
        assert err.strip() == f"spatial-pendulum: {said}", err
        deadline = time.monotonic() + 5
        while any(alive(p) for p in descendants(s.pid) | below) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(alive(p) for p in below), "a process of the server outlived it"
        thread.join(timeout=5)
        result = out["result"]
        assert isinstance(result, Exception) or result == (503, {
            "error": "the explorer is stopping; the run was not finished"}), result
    finally:
        s.stop()


@pytest.mark.slow  # waits out the header limit (5 s)
def test_silent_connections_are_closed_and_cannot_hold_the_server(server):
    """More silent connections than the server takes at once (MAX_CONNECTIONS): at
    first a request is turned away (uvicorn's 503), and after HEADER_TIMEOUT each
    silent connection has been closed by the server (its socket reads the end) and a
    request is served again."""
    from spatial_pendulum.explore.server import HEADER_TIMEOUT, MAX_CONNECTIONS

    silent = [socket.create_connection(("127.0.0.1", server.port), timeout=5)
              for _ in range(MAX_CONNECTIONS + 8)]
    try:
        time.sleep(0.5)  # every one accepted by the server's loop
        status, head, _ = exchange(server.port, "GET", "/api/defaults")
        assert status == 503 and head.get_all("X-Content-Type-Options") == ["nosniff"]
        time.sleep(HEADER_TIMEOUT + 1.0)
        for sock in silent:
            sock.settimeout(2)
            assert sock.recv(1) == b""  # closed by the server, not by us
        assert ask(server.port, "GET", "/api/defaults")[0] == 200
    finally:
        for sock in silent:
            sock.close()


@pytest.mark.slow  # waits out the header limit (5 s)
def test_headers_sent_slowly_are_served_in_time_and_dropped_past_it(server):
    """Half a request's headers, then the rest 1 s later: served. Half, then nothing
    (a slow-headers client): closed by the server once HEADER_TIMEOUT has passed."""
    from spatial_pendulum.explore.server import HEADER_TIMEOUT

    head = f"GET /api/defaults HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\n".encode()
    with socket.create_connection(("127.0.0.1", server.port), timeout=10) as timely, \
            socket.create_connection(("127.0.0.1", server.port), timeout=10) as slow:
        timely.sendall(head)
        slow.sendall(head)
        time.sleep(1.0)
        timely.sendall(b"Connection: close\r\n\r\n")
        answer = b""
        while chunk := timely.recv(65536):
            answer += chunk
        assert answer.startswith(b"HTTP/1.1 200 ")
        start = time.monotonic()
        slow.settimeout(HEADER_TIMEOUT + 3)
        assert slow.recv(1) == b""  # the server closed it
        assert HEADER_TIMEOUT - 1.5 < time.monotonic() - start + 1.0 < HEADER_TIMEOUT + 2


def read_response(sock: socket.socket) -> tuple[bytes, bytes]:
    """One response read off a keep-alive connection: its head and its body (by its
    Content-Length), nothing past it."""
    data = b""
    while b"\r\n\r\n" not in data:
        chunk = sock.recv(65536)
        assert chunk, f"the server closed the connection mid-response: {data[:300]!r}"
        data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    length = int(re.search(rb"(?im)^content-length: *(\d+)\r?$", head).group(1))
    while len(body) < length:
        chunk = sock.recv(65536)
        assert chunk, "the server closed the connection mid-body"
        body += chunk
    assert len(body) == length, "more than one response came"
    return head, body


@pytest.mark.slow  # waits out the header limit (5 s) twice
@pytest.mark.parametrize("trickle", [False, True])
def test_a_next_request_on_a_kept_alive_connection_must_send_its_headers_in_time(
        server, trickle):
    """One request answered on a keep-alive connection, a second one answered on it
    too (its headers whole at once), then half of a third request's headers and
    nothing more, or a byte every 0.5 s (a slow-headers client): the server closes
    the connection HEADER_TIMEOUT after that request's first byte (its socket reads
    the end), where uvicorn alone waits for ever (the first byte stops its
    keep-alive timer)."""
    from spatial_pendulum.explore.server import HEADER_TIMEOUT

    request = f"GET /api/defaults HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\n\r\n".encode()
    with socket.create_connection(("127.0.0.1", server.port), timeout=10) as sock:
        for _ in range(2):  # kept alive, the next headers within the limit: served
            sock.sendall(request)
            head, body = read_response(sock)
            assert head.startswith(b"HTTP/1.1 200 ") and b"connection: close" not in head
            assert "fields" in json.loads(body)
        half = request[:len(request) // 2]
        start = time.monotonic()
        if trickle:  # valid headers (a header's value growing), one byte at a time
            slow = request[:-2] + b"X-Pad: " + b"a" * 100
            sock.setblocking(False)
            closed = None
            for byte in slow:
                try:
                    sock.sendall(bytes([byte]))
                    got = sock.recv(1)
                    assert got == b"", f"the server answered the trickle: {got!r}"
                    closed = time.monotonic()
                    break
                except BlockingIOError:  # nothing to read yet: still open
                    pass
                except OSError:  # reset: closed by the server
                    closed = time.monotonic()
                    break
                if time.monotonic() - start > HEADER_TIMEOUT + 2:
                    break
                time.sleep(0.5)
            assert closed is not None, "the server let the headers trickle on"
            took = closed - start
        else:
            sock.sendall(half)
            sock.settimeout(HEADER_TIMEOUT + 2)
            try:
                got = sock.recv(1)
            except TimeoutError:
                got = None
            took = time.monotonic() - start
            assert got == b"", f"the server left the half-sent headers open {took:.1f} s"
        assert HEADER_TIMEOUT - 0.5 < took < HEADER_TIMEOUT + 2, took
