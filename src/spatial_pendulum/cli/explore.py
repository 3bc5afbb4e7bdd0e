"""``spatial-pendulum explore [--port N] [--time-limit S] [--workers N]``: the browser
app, served on 127.0.0.1."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "explore",
        help="a local browser app: set the pendulum with sliders, run, watch it move",
        description="Serve the explorer on 127.0.0.1 (this machine only) and print its "
        "address: a page where the parameters and the initial state are set with sliders "
        "and fields, a run is started, and the 3-D animation, the rates against t (the "
        "views of the paper's Figs. 4 and 5), the phase portraits and the conserved "
        "quantities update. What is typed is read like a configuration file (numbers "
        "only, nothing evaluated), with the same one-line messages. Only the explorer's "
        "own page is answered (Host and Origin checked); runs go to worker processes, "
        "each stopped at the time limit. Needs the extra 'explore' (starlette, uvicorn). "
        "Ctrl-C stops it.",
    )
    p.add_argument("--port", type=int, default=8765,
                   help="port on 127.0.0.1 (default 8765; 0: any free port, printed)")
    p.add_argument("--open", action="store_true",
                   help="open the page in the default web browser")
    p.add_argument("--time-limit", type=float, default=None, metavar="SECONDS",
                   help="stop a run after this many seconds (default 60; its worker "
                   "process is killed and the page told)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="runs at once, each in a worker process: 1..64 (default: the "
                   "cores, at most 64)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    from spatial_pendulum.explore.server import serve

    serve(args.port, open_browser=args.open, announce=lambda line: print(line, flush=True),
          time_limit=args.time_limit, workers=args.workers)
