"""``spatial-pendulum chaos-map CONFIG|--preset NAME --x AXIS --y AXIS --out MAP.nc``:
the finite-time largest Lyapunov exponent over a 2-D grid of parameters or initial
conditions, in parallel, as NetCDF and a PNG."""

from __future__ import annotations

import argparse
import math
from typing import Any

#: What an axis of the grid may vary: the geometry [degrees], the energy above the
#: hanging equilibrium [J], or one component of the initial state [rad, rad/s].
AXES = {"tilt": "deg", "axis_angle": "deg", "energy": "J", "theta": "rad", "phi": "rad",
        "theta_dot": "rad/s", "phi_dot": "rad/s"}
_STATE = ("theta", "phi", "theta_dot", "phi_dot")


def register(sub: argparse._SubParsersAction) -> None:
    from spatial_pendulum.cli.lyapunov import add_source

    p = sub.add_parser(
        "chaos-map",
        help="map of the finite-time largest Lyapunov exponent over a 2-D grid",
        description="For every point of the grid --x by --y, take the configuration with "
        "that point's values, integrate it for --t-total seconds with one tangent vector "
        "(Benettin's method) and record its finite-time largest Lyapunov exponent [1/s], in "
        "parallel over --workers processes. An axis is NAME:START:STOP:N with NAME one of "
        "tilt, axis_angle (degrees), energy (J above the hanging equilibrium: the hanging "
        "state with that kinetic energy in the mobile joint and p_theta = 0) or theta, phi, "
        "theta_dot, phi_dot (the initial state). Writes MAP.nc (lambda_max with the grid's "
        "coordinates and the metadata) and a PNG of the map.",
    )
    add_source(p)
    p.add_argument("--x", required=True, metavar="AXIS",
                   help="horizontal axis NAME:START:STOP:N, e.g. tilt:0:90:31")
    p.add_argument("--y", required=True, metavar="AXIS",
                   help="vertical axis NAME:START:STOP:N, e.g. energy:0.5:25:25")
    p.add_argument("--out", required=True, metavar="MAP.nc",
                   help="NetCDF-4 file of the map (lambda_max, failure, coordinates)")
    p.add_argument("--figure", metavar="FIG",
                   help="figure of the map: .png, .pdf or .svg (default: MAP.png beside "
                   "--out)")
    p.add_argument("--t-total", type=float, default=100.0, metavar="S",
                   help="integration time of each point [s] (default 100)")
    p.add_argument("--dt-orth", type=float, default=1.0, metavar="S",
                   help="time [s] between two QR re-orthonormalisations (default 1)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes (default: every core this process may use)")
    p.add_argument("--level", type=float, default=0.1, metavar="L",
                   help="exponent [1/s] above which a point counts as chaotic in the "
                   "printed summary (default 0.1; a regular orbit's finite-time exponent "
                   "decays like ln(t)/t, 0.046 at 100 s)")
    p.set_defaults(func=run)


def parse_axis(option: str, text: str) -> tuple[str, Any]:
    """``NAME:START:STOP:N`` as (name, the N values from START to STOP)."""
    import numpy as np

    from spatial_pendulum.errors import ConfigError

    parts = text.split(":")
    if len(parts) != 4 or parts[0] not in AXES:
        raise ConfigError(f"{option} must be NAME:START:STOP:N with NAME one of "
                          f"{', '.join(AXES)}, got {text!r}")
    try:
        start, stop = float(parts[1]), float(parts[2])
        n = int(parts[3])
    except ValueError:
        raise ConfigError(f"{option}: START and STOP must be numbers and N an integer, "
                          f"got {text!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop)) or n < 1 or (n > 1 and start == stop):
        raise ConfigError(f"{option}: START and STOP must be finite and differ, N >= 1, "
                          f"got {text!r}")
    if parts[0] == "energy" and min(start, stop) < 0:
        raise ConfigError(f"{option}: the energy above the hanging equilibrium must be "
                          f">= 0 J, got {text!r}")
    from spatial_pendulum.chaos.maps import grid_cost

    grid_cost(n, 1).check()  # one axis alone, before its values are made
    return parts[0], np.linspace(start, stop, n)


def point(tables: dict[str, Any], x_name: str, y_name: str, x: float, y: float) -> Any:
    """(system, y0) of one point of the grid: the configuration's tables with the
    point's values (module level, so that the workers can unpickle it)."""
    from spatial_pendulum.chaos.poincare import hanging_kick
    from spatial_pendulum.io.config import from_dict
    from spatial_pendulum.model.compiled import Model

    data = {section: dict(keys) for section, keys in tables.items()}
    energy = None
    for name, value in ((x_name, x), (y_name, y)):
        if name in ("tilt", "axis_angle"):
            data["model"][name] = float(value)
        elif name == "energy":
            energy = float(value)
        else:
            data["initial"][name] = float(value)
    cfg = from_dict(data, source=f"chaos-map point {x_name} = {x:g}, {y_name} = {y:g}")
    model = Model(cfg.params)
    y0 = cfg.y0 if energy is None else hanging_kick(model, energy)
    return model.system(), y0


def run(args: argparse.Namespace) -> None:
    from functools import partial
    from pathlib import Path

    import numpy as np

    from spatial_pendulum.chaos import chaos_map
    from spatial_pendulum.cli.lyapunov import load_source, positive, solver_of, source_inputs
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.io.output import (
        Transaction,
        check_netcdf_backend,
        check_output_path,
        metadata,
        png_metadata,
        write_netcdf,
    )
    from spatial_pendulum.simulation.simulate import ProgressBar
    from spatial_pendulum.viz.chaos import plot_chaos_map
    from spatial_pendulum.viz.common import figure_format, new_figure, save_figure

    if Path(args.out).suffix.lower() != ".nc":
        raise ConfigError(f"--out must end in .nc (a NetCDF-4 file), got {args.out!r}")
    figure = args.figure or str(Path(args.out).with_suffix(".png"))
    fmt = figure_format(figure, name="--figure")
    x_name, gx = parse_axis("--x", args.x)
    y_name, gy = parse_axis("--y", args.y)
    if x_name == y_name:
        raise ConfigError(f"--x and --y must vary two different things, got {x_name!r} twice")
    from spatial_pendulum.chaos.maps import grid_cost

    grid_cost(gx.size, gy.size).check()  # the whole grid, refused up front
    names = {x_name, y_name}
    if "energy" in names and names & set(_STATE):
        raise ConfigError("an energy axis sets the whole initial state; it cannot be combined "
                          f"with an axis of the state ({', '.join(sorted(names & set(_STATE)))})")
    cfg = load_source(args)
    t_total = positive("--t-total", args.t_total)
    solver = solver_of(cfg, args, t_total)
    check_netcdf_backend()
    out = check_output_path(args.out)
    fig_path = check_output_path(figure, name="--figure")
    tables = {k: v for k, v in cfg.inputs().items() if k != "defaulted"}
    point(tables, x_name, y_name, float(gx[0]), float(gy[0]))  # a bad value fails here, once
    total = gx.size * gy.size
    bar = ProgressBar(not args.quiet, total * t_total, desc="chaos-map")
    try:
        ds = chaos_map(partial(point, tables, x_name, y_name), gx, gy, t_total=t_total,
                       dt_orth=args.dt_orth, solver=solver, x_name=x_name, y_name=y_name,
                       workers=args.workers, progress=lambda done, n: bar(done * t_total))
    finally:
        bar.close()
    for name in (x_name, y_name):
        ds[name].attrs["units"] = AXES[name]
    lam = ds["lambda_max"].values
    settings = {"x": args.x, "y": args.y, "t_total": t_total, "dt_orth": args.dt_orth,
                "workers": args.workers}
    meta = metadata(source_inputs(cfg, args, solver, settings),
                    {"failed_points": int(np.isnan(lam).sum()),
                     "chaotic_fraction": float(np.mean(lam > args.level)), "level": args.level})
    import json

    ds.attrs["metadata_json"] = json.dumps(meta, default=str)
    with Transaction() as tx:
        write_netcdf(tx.path(out), ds)
        fig = new_figure((7.5, 5.6))
        ax = fig.subplots()
        plot_chaos_map(ds, ax=ax, level=args.level)
        fig.suptitle(f"Finite-time largest Lyapunov exponent over {t_total:g} s: {cfg.source}",
                     fontsize="medium")
        save_figure(fig, tx.path(fig_path, name="--figure"), fmt, png_metadata(meta))
    if args.quiet:
        return
    def most(a: Any, f: Any) -> str:
        return f"{f(a):.3g}" if np.isfinite(a).any() else "-"

    print(f"{total} points, {t_total:g} s each: lambda_max from {most(lam, np.nanmin)} to "
          f"{most(lam, np.nanmax)} 1/s; {np.mean(lam > args.level):.0%} above "
          f"{args.level:g} 1/s"
          + (f"; {int(np.isnan(lam).sum())} failed" if np.isnan(lam).any() else ""))
    unit = AXES[y_name]
    for j, xv in enumerate(gx):
        column = lam[:, j]
        above = np.flatnonzero(column > args.level)
        onset = f"{gy[above[0]]:.4g} {unit}" if above.size else "-"
        print(f"  {x_name} = {xv:8.4g} {AXES[x_name]}: first {y_name} above the level "
              f"{onset}, max {most(column, np.nanmax)} 1/s")
    print(f"wrote {out}, {fig_path}")
