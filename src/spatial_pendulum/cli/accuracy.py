"""``spatial-pendulum accuracy CONFIG --out DIR``: the work-precision study of
every integrator against the exact reference (vertical fixed axis)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "accuracy",
        help="work-precision diagram of every integrator against the exact solution",
        description="Integrate CONFIG's initial state to its t_end with every method of "
        "the package (RK4, DOP853, Vern9, Taylor, the implicit midpoint rule, the "
        "Gauss-Legendre methods...) at several steps and tolerances, and with SciPy's "
        "solve_ivp "
        "(DOP853, Radau, LSODA) and heyoka's Taylor integrator in the same run; measure the "
        "error at t_end against the exact solution (tilt = 0 only), the wall time and the "
        "right-hand-side evaluations. Also integrate 1000 periods with RK4, DOP853, the "
        "midpoint rule and gauss6 and record the energy error. Writes accuracy.json, "
        "work_precision.csv, work_precision.png and energy_long_run.png (.pdf or .svg with "
        "--format) into DIR.",
    )
    p.add_argument("config", help="TOML run configuration ([initial] state, [solver] t_end)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    p.add_argument("--format", choices=("png", "pdf", "svg"), default="png",
                   help="format of the figures (default: png; pdf and svg are vector "
                   "formats for papers)")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.add_argument("--quiet", action="store_true", help="no progress or summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    from spatial_pendulum.analysis import accuracy
    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.reports.accuracy import output_paths, write_study

    cfg = load_config(args.config)
    output_paths(args.out, force=args.force, fmt=args.format)  # refuse before the long run
    from spatial_pendulum.cli._process import Stages

    stages = Stages(None, enabled=not args.quiet, desc="accuracy")
    try:
        study = accuracy.work_precision(cfg.params, cfg.y0, float(cfg.solver["t_end"]),
                                        settings=accuracy.DEFAULT_SETTINGS, progress=stages)
    finally:
        stages.close()
    paths = write_study(study, args.out, cfg.inputs(), force=args.force, fmt=args.format)
    if args.quiet:
        return
    print(f"exact: {study.orbit.motion}, period {study.orbit.period:.15g} s; "
          f"error at t_end = {study.t_end:g} s (rad):")
    print(f"  {'integrator':<14} {'setting':<12} {'error':>10} {'wall [s]':>10} {'nfev':>9}")
    for p in study.points:
        nfev = "-" if p.nfev is None else str(p.nfev)
        print(f"  {p.integrator:<14} {p.setting:<12} {p.error:10.3e} {p.wall_time:10.3e} "
              f"{nfev:>9}")
    for r in study.energy_runs:
        first, last = r.growth()
        print(f"  long run {r.integrator:<9} {r.setting:<12} max |dE| first/last tenth: "
              f"{first:.3e} / {last:.3e} J")
    print("wrote " + ", ".join(str(p) for p in paths))
