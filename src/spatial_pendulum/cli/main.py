"""``spatial-pendulum``: a thin command line over the library.

Each command lives in its own module of this package and exposes
``register(subparsers)`` (command modules import only argparse at top level); the
function it sets as ``func`` receives the parsed arguments, calls the library and
writes the output. Heavy modules (numba, sympy, matplotlib, mujoco) are imported
inside the commands, so ``--version`` is fast.

Errors of the package (bad parameters, configs, options) are printed as one line
``spatial-pendulum: error: ...`` with exit status 2; a run that fails numerically
exits with status 3.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Sequence
from importlib import import_module
from typing import Any

from spatial_pendulum._version import __version__

#: Command modules, in the order of ``--help``.
COMMANDS = (
    "spatial_pendulum.cli.simulate",
    "spatial_pendulum.cli.plot",
    "spatial_pendulum.cli.paper",
    "spatial_pendulum.cli.equations",
    "spatial_pendulum.cli.validate",
    "spatial_pendulum.cli.exact",
    "spatial_pendulum.cli.accuracy",
    "spatial_pendulum.cli.control",
    "spatial_pendulum.cli.identify",
    "spatial_pendulum.cli.lyapunov",
    "spatial_pendulum.cli.poincare",
    "spatial_pendulum.cli.divergence",
    "spatial_pendulum.cli.chaos_map",
    "spatial_pendulum.cli.orbits",
    "spatial_pendulum.cli.sweep",
    "spatial_pendulum.cli.animate",
    "spatial_pendulum.cli.explore",
)

EXIT_USAGE = 2
EXIT_FAILED_RUN = 3

#: Said on stderr, on a terminal, before a command whose kernels numba has not
#: cached yet (``_cache.kernels_cached``): the wait that follows is compilation.
COMPILE_NOTICE = "spatial-pendulum: compiling kernels, first run only, about 10 s"
UNCACHED_NOTICE = ("spatial-pendulum: compiling kernels, about 10 s (no writable cache "
                   "folder, so on every run: docs/errors.md)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="spatial-pendulum",
        description="Dynamics of two-joint spatial (Furuta-type) pendulums.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        import_module(name).register(sub)
    return parser


def _fast_version(argv: Sequence[str]) -> bool:
    if list(argv) == ["--version"]:
        print(f"spatial-pendulum {__version__}")
        return True
    return False


def main(argv: Sequence[str] | None = None) -> int:
    from spatial_pendulum.cli._process import guarded_streams

    with guarded_streams():
        code = _main(list(sys.argv[1:] if argv is None else argv))
    if argv is None:  # the process's own command (the script, python -m), not a caller's
        _end_if_hdf5_broken(code)
    return code


def _end_if_hdf5_broken(code: int) -> None:
    """End the process now, without the interpreter's teardown, where an HDF5 file's
    close failed (a disk that filled inside HDF5): the library's teardown of that file
    would crash the process (exit 139) after the one-line message and the clean-up.
    Only for the command run as the process (``main()`` without arguments): a program
    or test that calls ``main(argv)`` keeps its process (and HDF5's teardown)."""
    stream = sys.modules.get("spatial_pendulum.io.stream")
    if stream is not None and stream.hdf5_broken():
        for out in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                out.flush()
        os._exit(code)


def _main(argv: list[str]) -> int:
    if _fast_version(argv):
        return 0
    parser = build_parser()
    args = parser.parse_args(argv)  # usage errors: SystemExit(2), as argparse does
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    compile_notice(args)
    from spatial_pendulum.cli._process import Terminated, signals_as_exceptions
    from spatial_pendulum.errors import USER_ERRORS, RunFailed
    from spatial_pendulum.io.output import policy

    inputs = [getattr(args, "config", None), getattr(args, "run", None)]
    pol = None
    try:
        with signals_as_exceptions(), policy(force=getattr(args, "force", False),
                                             inputs=inputs) as pol:
            args.func(args)
    except RunFailed as exc:
        print(f"spatial-pendulum: failed: {_one_line(exc)}", file=sys.stderr)
        return EXIT_FAILED_RUN
    except USER_ERRORS as exc:
        print(f"spatial-pendulum: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"spatial-pendulum: interrupted{_written(pol)}", file=sys.stderr)
        return 130
    except Terminated as exc:
        print(f"spatial-pendulum: stopped by {exc.name}{_written(pol)}", file=sys.stderr)
        return 128 + exc.signum
    return 0


def compile_notice(args: argparse.Namespace, stream: Any = None) -> bool:
    """Say that the kernels are compiled, where numba's cache does not hold them.

    Only on a terminal and without ``--quiet``, like the progress bars; not for
    ``equations`` without a configuration, which compiles nothing.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    stream : file, optional
        Where to say it; ``sys.stderr`` by default.

    Returns
    -------
    bool
        Whether the notice was written.
    """
    stream = sys.stderr if stream is None else stream
    if getattr(args, "quiet", False) or stream is None or not stream.isatty():
        return False
    if args.command == "equations" and getattr(args, "config", None) is None:
        return False
    from spatial_pendulum import _cache

    if _cache.kernels_cached() is not False:
        return False
    uncached = _cache.CHOICE is not None and _cache.CHOICE.mode == "uncached"
    print(UNCACHED_NOTICE if uncached else COMPILE_NOTICE, file=stream, flush=True)
    return True


def _one_line(exc: BaseException) -> str:
    """Messages of other libraries (HDF5, MuJoCo) may span lines: folded to one."""
    return " ".join(str(exc).split())


def _written(pol: object) -> str:
    committed = getattr(pol, "committed", [])
    if committed:
        return f"; already written: {', '.join(repr(str(p)) for p in committed)}"
    return "; no output written"


if __name__ == "__main__":
    sys.exit(main())
