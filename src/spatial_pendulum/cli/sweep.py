"""``spatial-pendulum sweep SWEEP.toml --out DIR [--scheduler ADDRESS]``: a grid or a
seeded random sample over parameters and initial values, the chosen quantities of
every trajectory written to DIR/sweep.nc with the sweep definition."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="integrate a grid or a random sample of parameters and initial values",
        description="Read SWEEP.toml (a base case: preset = NAME, config = FILE or the "
        "tables of a configuration; [sweep.vary]: the keys to vary, as grid axes or with "
        "random = {samples, seed} as ranges; record = [...]: final_state, energy_drift, "
        "max_abs_theta, max_abs_phi, period, lyapunov; with [joints] or [torque] in the "
        "base case, their numbers varied too: energy_balance_error, max_torque), "
        "integrate every point and write DIR/sweep.nc (one "
        "row per trajectory, the sampled values as coordinates, the sweep file and its "
        "SHA-256 as attributes) and DIR/sweep.json (metadata and summary). Runs here by "
        "default, or on a running Dask cluster with --scheduler: the same bits either way "
        "(docs/sweeps.md).",
    )
    p.add_argument("config", metavar="SWEEP.toml", help="the sweep file (docs/sweeps.md)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder of the outputs sweep.nc and sweep.json (created if missing)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run the chunks on the dask.distributed scheduler at ADDRESS (e.g. "
                        "tcp://10.0.0.5:8786); by default they run here")
    p.add_argument("--connect-timeout", type=float, default=3.0, metavar="S",
                   help="seconds to wait for --scheduler to answer (default 3)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="threads of a local run (default: every core this process may use)")
    p.add_argument("--allow-large", action="store_true",
                   help="run a sweep with more points than its [sweep] max_points")
    p.add_argument("--force", action="store_true",
                   help="replace existing output files (regular files only)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    import math
    from pathlib import Path

    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.io.output import check_netcdf_backend, check_output_dir
    from spatial_pendulum.io.sweep import load_sweep
    from spatial_pendulum.reports.sweep import (
        FORMATS,
        check_method,
        check_points,
        connect,
        run_sweep,
        write_sweep,
    )

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")
    if not (math.isfinite(args.connect_timeout) and args.connect_timeout > 0):
        raise ConfigError(f"--connect-timeout must be a finite number > 0 s, got "
                          f"{args.connect_timeout!r}")
    if args.workers is not None and args.scheduler is not None:
        raise ConfigError("--workers sets the threads of a local run; with --scheduler the "
                          "cluster's workers run the chunks: leave --workers out")
    defn = load_sweep(args.config, allow_large=args.allow_large)
    out = Path(args.out)
    check_output_dir(out, files=[out / FORMATS["netcdf"], out / "sweep.json"],
                     force=args.force)
    check_netcdf_backend()
    check_points(defn, defn.values())  # every parameter set, before anything runs
    check_method(defn)  # what the method cannot integrate of the records
    client = connect(args.scheduler, args.connect_timeout) if args.scheduler else None
    try:
        result = run_sweep(defn, scheduler=client, workers=args.workers,
                           progress=not args.quiet)
    finally:
        if client is not None:
            client.close()
    files = write_sweep(defn, result, out)
    if args.quiet:
        return
    status = result.dataset["status"].values
    where = (f"on {result.run['workers']} Dask workers" if client is not None
             else "locally")
    failed = int((status < 0).sum())
    print(f"{status.size} points {where} in {result.run['elapsed_s']:.3g} s"
          + (f"; {failed} failed (NaN, status < 0)" if failed else ""))
    print(f"wrote {', '.join(str(f) for f in files)}")
