"""``spatial-pendulum simulate CONFIG.toml --out run.csv`` (or ``run.nc``)."""

from __future__ import annotations

import argparse

#: Output formats by file extension.
FORMATS = {".csv": "csv", ".nc": "netcdf"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate",
        help="integrate one configuration and write the trajectory",
        description="Integrate CONFIG.toml and write t,theta,phi,theta_dot,phi_dot,energy,"
        "p_theta as CSV (run.csv) or NetCDF (run.nc), chosen by the extension of --out, with "
        "the run's metadata in a JSON file named after the output (run.csv.json).",
    )
    p.add_argument("config", help="TOML run configuration (keys: README, 'Configuration files')")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output file: NAME.csv (CSV) or NAME.nc (NetCDF-4); its metadata is "
                        "written to FILE.json")
    p.add_argument("--format", choices=tuple(FORMATS.values()), default=None,
                   help="output format; optional, it must agree with the extension of --out")
    p.add_argument("--force", action="store_true",
                   help="replace existing output files (regular files only)")
    p.add_argument("--partial", action="store_true",
                   help="if the run fails or is interrupted, keep what was computed, labelled "
                        "as partial in FILE.json (\"complete\": false, where and why it "
                        "stopped); by default nothing is written")
    p.add_argument("--allow-long", action="store_true",
                   help="run even beyond the limits on steps (1e10) and output size (10 GB) "
                        "that otherwise refuse a runaway run up front")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    from spatial_pendulum.cli.orbits import add_orbit_options

    add_orbit_options(p)
    p.set_defaults(func=run)


def output_format(out: str, given: str | None) -> str:
    """The format of ``--out`` from its extension; ``--format`` must agree."""
    from pathlib import Path

    from spatial_pendulum.errors import ConfigError

    suffix = Path(out).suffix.lower()
    fmt = FORMATS.get(suffix)
    if fmt is None:
        raise ConfigError(f"--out must end in {' or '.join(FORMATS)} (the format follows the "
                          f"extension), got {out!r}")
    if given is not None and given != fmt:
        raise ConfigError(f"--format {given} contradicts --out {out!r} (a {suffix} file is "
                          f"{fmt}); leave --format out")
    return fmt


def run(args: argparse.Namespace) -> None:
    import math
    from pathlib import Path

    from spatial_pendulum.cli.orbits import with_orbit
    from spatial_pendulum.integrate import SOLVERS
    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.io.output import check_netcdf_backend, check_output_path
    from spatial_pendulum.io.runs import metadata_path, run_and_write

    fmt = output_format(args.out, args.format)
    cfg = with_orbit(load_config(args.config), args)
    out = check_output_path(args.out, force=args.force)
    meta = check_output_path(metadata_path(Path(out)), force=args.force, name="metadata file")
    if fmt == "netcdf":
        check_netcdf_backend()  # before the run, not after it
    s = run_and_write(cfg, out, meta, fmt=fmt, progress=not args.quiet, partial=args.partial,
                      limits=not args.allow_long)
    if not args.quiet:
        print(f"wrote {out} ({s['samples']} samples) and {meta}")
        if s["p_theta_conserved"]:  # a vertical axis or g = 0: its change is an error
            p_theta = f"p_theta drift {s['p_theta_drift']:.3e} kg m^2/s"
        else:  # gravity torques the tilted axis: p_theta changes, as it should
            lo, hi = s["p_theta_range"]
            vertical = cfg.params.tilt in (0.0, math.pi) or cfg.params.g == 0.0
            why = "a force acts on joint 1" if vertical else "the fixed axis is not vertical"
            p_theta = (f"p_theta from {lo:.6g} to {hi:.6g} kg m^2/s (not conserved: "
                       f"{why})")
        if s.get("forced"):  # the energy changes by the work done: its balance is the check
            energy = (f"energy balance error {s['energy_balance_error']:.3e} J (work "
                      f"{s['work']:.6g} J, dissipated {s['dissipation']:.6g} J)")
        else:
            energy = f"energy drift {s['energy_drift']:.3e} J"
        what = SOLVERS[cfg.solver["method"]].evaluations  # what nfev counts
        print(f"steps {s['nsteps']}, {what} {s['nfev']}, {energy}, {p_theta}")
