"""The explorer's worker process: it runs forms, one at a time, for the pool of
:mod:`spatial_pendulum.explore.pool`, which kills it when a run passes the time limit.

The protocol, over one :class:`multiprocessing.connection.Connection`: the worker
sends ``b"ready"`` once it is started, then for each message it receives (the form,
JSON bytes) it sends one answer, ``b"<status>\\n"`` followed by the JSON body (the
player's data, or ``{"error": ...}`` / ``{"failed": ...}``, one line). It ends when
the connection closes. It ignores SIGINT (Ctrl-C in a terminal reaches the whole
process group; the server stops its workers itself) and, on Linux, dies with its
parent (``PR_SET_PDEATHSIG``), so that no run outlives a server killed outright.
"""

from __future__ import annotations

import contextlib
import json
import signal
import sys
from typing import Any

#: What a worker imports before it says ready (the forkserver imports it once, for
#: every worker it forks): the run and the player's data.
PRELOAD = ("spatial_pendulum.explore.worker", "spatial_pendulum.explore.form",
           "spatial_pendulum.io.runs", "spatial_pendulum.viz.page")
#: The answers' statuses: a run, bad input, a failed run, an error of the program.
OK, BAD_INPUT, FAILED, INTERNAL = 200, 400, 422, 500


def encode(data: Any) -> bytes:
    """JSON as Starlette's JSONResponse writes it (no NaN: it is no JSON)."""
    return json.dumps(data, ensure_ascii=False, allow_nan=False, indent=None,
                      separators=(",", ":")).encode("utf-8")


def one_line(exc: BaseException) -> str:
    """A message on one line (as the command line prints it)."""
    return " ".join(str(exc).split())


def plots() -> list[dict[str, Any]]:
    """The explorer's plots: the rates against t (the views of the paper's Figs. 4
    and 5), the angles, the phase portraits (phi, phi_dot) and (theta_dot,
    phi_dot), and the energy error."""
    from spatial_pendulum.viz.common import RATE_TITLES
    from spatial_pendulum.viz.page import plot_spec

    return [
        plot_spec("theta_dot", f"Fig. 4 view: {RATE_TITLES['theta_dot']}", "t", ["theta_dot"]),
        plot_spec("phi_dot", f"Fig. 5 view: {RATE_TITLES['phi_dot']}", "t", ["phi_dot"]),
        plot_spec("angles", "joint angles", "t", ["theta", "phi"]),
        plot_spec("phase", "phase portrait (φ, dφ/dt)", "phi", ["phi_dot"]),
        plot_spec("phase_rates", "phase portrait (dθ/dt, dφ/dt)", "theta_dot", ["phi_dot"]),
        plot_spec("energy_error", "energy error", "t", ["energy_error"]),
    ]


def compute(form: Any) -> dict[str, Any]:
    """Run the form's configuration and return the player's data, with the run's
    ``summary`` and ``inputs``. Raises the package's errors (bad input,
    :class:`RunFailed`)."""
    from spatial_pendulum.errors import RunFailed
    from spatial_pendulum.explore.form import config_from_form
    from spatial_pendulum.io.runs import run_config
    from spatial_pendulum.viz.page import plain_caption, player_data

    cfg = config_from_form(form)
    traj = run_config(cfg)
    if not traj.success:
        raise RunFailed(f"{traj.message[:1].lower()}{traj.message[1:].rstrip('.')}")
    inputs = cfg.inputs()
    text = plain_caption(inputs)
    title = f"{traj.t.size} samples, t = {traj.t[0]:g} to {traj.t[-1]:g} s"
    data = player_data(cfg.params, traj.columns(), title=title, caption=text, plots=plots())
    data["summary"] = traj.summary()
    data["inputs"] = inputs
    return data


def answer(payload: bytes) -> tuple[int, bytes]:
    """The status and the JSON body of the answer to one form (JSON bytes)."""
    from spatial_pendulum.errors import USER_ERRORS, RunFailed

    try:
        return OK, encode(compute(json.loads(payload)))
    except RunFailed as exc:
        return FAILED, encode({"failed": one_line(exc)})
    except USER_ERRORS as exc:
        return BAD_INPUT, encode({"error": one_line(exc)})
    except Exception as exc:  # a bug: one line for the page, the type for the report
        print(f"spatial-pendulum explore: worker: {type(exc).__name__}: {one_line(exc)}",
              file=sys.stderr, flush=True)
        return INTERNAL, encode({"error": f"internal error of the explorer "
                                          f"({type(exc).__name__}): {one_line(exc)}"})


def warm() -> None:
    """A run of 0.02 s of each method of the form, before the worker says ready: numba's
    kernels compiled, or loaded from its cache, outside any run's time limit (a
    compile stopped midway would never reach the cache, and every later run would
    compile again). A failure is said on stderr and left to the runs to report."""
    from spatial_pendulum.explore.form import METHOD_OPTIONS, defaults

    for method, options in METHOD_OPTIONS.items():
        form = defaults()
        form["solver"].update(method=method, t_end="0.02", output_dt="0.01")
        if "dt" in options:
            form["solver"]["dt"] = "0.01"
        try:
            compute(form)
        except Exception as exc:  # each run reports it on its own
            print(f"spatial-pendulum explore: worker: warming {method} failed: "
                  f"{type(exc).__name__}: {one_line(exc)}", file=sys.stderr, flush=True)


def die_with_parent() -> None:
    """On Linux, SIGKILL this process when its parent ends (prctl PR_SET_PDEATHSIG)."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import os

    pr_set_pdeathsig = 1
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL)
    if os.getppid() == 1:  # the parent ended before the call
        os._exit(1)


def main(conn: Any) -> None:
    """The worker's loop (the target of its process)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()
    from importlib import import_module

    for name in PRELOAD:
        import_module(name)
    warm()
    try:
        conn.send_bytes(b"ready")
    except OSError:  # the pool closed before it was ready
        return
    while True:
        try:
            payload = conn.recv_bytes()
        except (EOFError, OSError):
            return
        status, body = answer(payload)
        try:
            conn.send_bytes(b"%d\n" % status + body)
        except OSError:
            return
