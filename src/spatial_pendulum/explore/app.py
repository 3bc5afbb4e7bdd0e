"""The explorer's web application (Starlette): the page, its defaults and the run.

Routes:

* ``GET /``: the page (:func:`spatial_pendulum.explore.page.page`), self-contained,
  never in another site's frame (:data:`PAGE_HEADERS`);
* ``GET /api/defaults``: the form's fields and their initial text;
* ``POST /api/run``: the form's text as JSON (sections of fields); the answer is the
  player's data (:func:`spatial_pendulum.viz.page.player_data`) with the run's
  summary, or ``{"error": "..."}`` (status 400: bad input, the command line's
  one-line message) or ``{"failed": "..."}`` (status 422: the run failed; 504: it
  passed the time limit and was stopped).

Every request passes the gate of :mod:`spatial_pendulum.explore.guard` first (Host,
Origin, content type, body size). The form is read and checked here, in the server
(bad input is answered at once, whatever the runs are doing); the run goes to a
worker process of :mod:`spatial_pendulum.explore.pool`, so that runs go side by
side up to the pool's size and one that passes the time limit is killed. An error
of the program is ``{"error": "internal error ..."}`` (500), never a traceback.
"""

from __future__ import annotations

import json
from typing import Any

#: Headers of the page's responses: no other site's page may show it in a frame
#: (clickjacking: a run started by a click meant for the other page);
#: ``X-Content-Type-Options`` is on every response (the server's
#: :data:`spatial_pendulum.explore.server.RESPONSE_HEADERS`).
PAGE_HEADERS = {"Content-Security-Policy": "frame-ancestors 'none'",
                "X-Frame-Options": "DENY"}


def create_app(pool: Any = None) -> Any:
    """The Starlette application of the explorer, its runs in ``pool`` (a
    :class:`spatial_pendulum.explore.pool.Pool`; by default one worker per core, at
    most :data:`spatial_pendulum.explore.pool.MAX_WORKERS`, and the default time
    limit); the pool is ``app.state.pool``."""
    import asyncio
    import contextlib

    from starlette.applications import Starlette
    from starlette.middleware import Middleware
    from starlette.requests import Request
    from starlette.responses import HTMLResponse, JSONResponse, Response
    from starlette.routing import Route

    from spatial_pendulum.errors import USER_ERRORS
    from spatial_pendulum.explore.form import (
        FIELDS,
        METHOD_OPTIONS,
        SOLVER_OPTIONS,
        config_from_form,
        defaults,
        read_form,
    )
    from spatial_pendulum.explore.guard import Guard
    from spatial_pendulum.explore.page import page
    from spatial_pendulum.explore.pool import Pool, default_workers
    from spatial_pendulum.explore.worker import one_line

    html = page()
    pool = Pool(default_workers()) if pool is None else pool

    async def index(request: Request) -> HTMLResponse:
        return HTMLResponse(html, headers=PAGE_HEADERS)

    async def form_defaults(request: Request) -> JSONResponse:
        fields = [{"section": f.section, "key": f.key, "label": f.label, "unit": f.unit,
                   "slider": f.slider, "choices": list(f.choices), "hint": f.hint}
                  for f in FIELDS]
        return JSONResponse({"fields": fields, "values": defaults(),
                             "method_options": {k: list(v) for k, v in METHOD_OPTIONS.items()},
                             "solver_options": list(SOLVER_OPTIONS)})

    async def run(request: Request) -> Response:
        try:
            form = read_form(await request.body())
            config_from_form(form)  # bad input: answered here, without a worker
        except USER_ERRORS as exc:
            return JSONResponse({"error": one_line(exc)}, status_code=400)
        answer = await pool.run(json.dumps(form).encode())
        return Response(answer.body, status_code=answer.status, media_type="application/json")

    async def internal_error(request: Request, exc: Exception) -> JSONResponse:
        return JSONResponse({"error": f"internal error of the explorer "
                                      f"({type(exc).__name__}): {one_line(exc)}"},
                            status_code=500)

    @contextlib.asynccontextmanager
    async def lifespan(app: Any) -> Any:
        warm = asyncio.get_running_loop().create_task(pool.prestart())
        try:
            yield
        finally:
            pool.close()
            warm.cancel()

    app = Starlette(routes=[
        Route("/", index),
        Route("/api/defaults", form_defaults),
        Route("/api/run", run, methods=["POST"]),
    ], middleware=[Middleware(Guard)], exception_handlers={Exception: internal_error},
        lifespan=lifespan)
    app.state.pool = pool
    return app
