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
        "tilt, axis_angle (degrees), energy (J above the hanging equilibrium) or theta, phi, "
        "theta_dot, phi_dot (the initial state). With an energy axis each cell is --samples "
        "states drawn (seeded by --seed) on that energy surface, uniformly in the canonical "
        "coordinates (theta, p_theta) of the Poincare section phi = 0 with phi_dot > 0: theta "
        "uniform in [-pi, pi), p_theta uniform where the energy allows it (rejection), "
        "phi_dot from the energy; the map is the fraction of them whose exponent exceeds "
        "--level. With --one-orbit it is instead the one orbit from the hanging equilibrium "
        "with that kinetic energy shared equally by the two joints (M11 theta_dot^2 = M22 "
        "phi_dot^2, both > 0; chaos.poincare.hanging_kick). Without an energy axis each "
        "point is the one orbit from the configuration's initial state. Writes MAP.nc "
        "(lambda_max with the grid's coordinates and the metadata; with samples also "
        "chaotic_fraction and the states) and a PNG of the map.",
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
    p.add_argument("--level", type=float, default=None, metavar="L",
                   help="exponent [1/s] above which a state counts as chaotic (default: 4 "
                   "ln(1 + T) / T over T = --t-total seconds, 4 times a regular orbit's "
                   "decay: 0.185 at 100 s, 0.106 at 200 s; chaos.maps.regular_level)")
    p.add_argument("--samples", type=int, default=None, metavar="N",
                   help="states a cell on the energy surface, with an energy axis "
                   "(default 16)")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the sampled states (default 0; each cell's own seed "
                   "follows from it and the cell: chaos.maps.cell_seed)")
    p.add_argument("--one-orbit", action="store_true",
                   help="with an energy axis: one orbit a point, the hanging state kicked "
                   "with that energy in both joints, instead of --samples states")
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


def _model(tables: dict[str, Any], x_name: str, y_name: str, x: float,
           y: float) -> tuple[Any, Any, float | None]:
    """(configuration, model, energy above the hanging equilibrium or None) of one
    point of the grid: the configuration's tables with the point's values."""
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
    return cfg, Model(cfg.params), energy


def point(tables: dict[str, Any], x_name: str, y_name: str, x: float, y: float) -> Any:
    """(system, y0) of one point of the grid (one orbit): the configuration's initial
    state, or with an energy axis the hanging state kicked with it (module level, so
    that the workers can unpickle it by reference)."""
    from spatial_pendulum.chaos.poincare import hanging_kick

    cfg, model, energy = _model(tables, x_name, y_name, x, y)
    y0 = cfg.y0 if energy is None else hanging_kick(model, energy)
    return model.system(), y0


def surface_point(tables: dict[str, Any], x_name: str, y_name: str, samples: int, x: float,
                  y: float, seed: int) -> Any:
    """(system, states) of one cell: ``samples`` states on the energy surface ``energy``
    J above the hanging equilibrium, drawn with ``seed`` uniformly in the section's
    (theta, p_theta) (:func:`~spatial_pendulum.chaos.poincare.section_states` on phi =
    0, phi_dot > 0). A surface that does not reach the section is a failed cell."""
    from spatial_pendulum.analysis.linear import hanging_equilibrium
    from spatial_pendulum.chaos.poincare import section_states
    from spatial_pendulum.errors import RunFailed

    _, model, energy = _model(tables, x_name, y_name, x, y)
    assert energy is not None  # the caller has an energy axis
    total = hanging_equilibrium(model).potential + energy
    try:
        states = section_states(model, total, samples, seed=seed)
    except ValueError as exc:  # no state on the section at this energy
        raise RunFailed(f"no states at {energy:g} J above the hanging equilibrium: "
                        f"{exc}") from None
    return model.system(), states


def run(args: argparse.Namespace) -> None:
    from functools import partial
    from pathlib import Path

    import numpy as np

    from spatial_pendulum.chaos import chaos_map
    from spatial_pendulum.chaos.maps import chaotic_fraction, grid_cost, regular_level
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
    names = {x_name, y_name}
    surface = "energy" in names and not args.one_orbit
    if "energy" not in names and (args.samples is not None or args.one_orbit):
        raise ConfigError(f"--{'samples' if args.samples is not None else 'one-orbit'} needs "
                          f"an energy axis (--x or --y energy:START:STOP:N), got {x_name} and "
                          f"{y_name}")
    if args.one_orbit and args.samples is not None:
        raise ConfigError(f"--samples and --one-orbit exclude each other, got --samples "
                          f"{args.samples} and --one-orbit")
    samples = (16 if args.samples is None else args.samples) if surface else None
    if samples is not None and samples < 1:
        raise ConfigError(f"--samples must be an integer >= 1, got {samples}")
    if args.seed < 0:
        raise ConfigError(f"--seed must be an integer >= 0, got {args.seed}")
    grid_cost(gx.size, gy.size, 1, samples or 1).check()  # the whole grid, refused up front
    if "energy" in names and names & set(_STATE):
        raise ConfigError("an energy axis sets the whole initial state; it cannot be combined "
                          f"with an axis of the state ({', '.join(sorted(names & set(_STATE)))})")
    cfg = load_source(args)
    t_total = positive("--t-total", args.t_total)
    level = regular_level(t_total) if args.level is None else args.level
    if not math.isfinite(level):
        raise ConfigError(f"--level must be a finite number [1/s], got {args.level!r}")
    solver = solver_of(cfg, args, t_total)
    check_netcdf_backend()
    out = check_output_path(args.out)
    fig_path = check_output_path(figure, name="--figure")
    tables = {k: v for k, v in cfg.inputs().items() if k != "defaulted"}
    build = (partial(point, tables, x_name, y_name) if samples is None
             else partial(surface_point, tables, x_name, y_name, samples))
    per = samples or 1
    total = gx.size * gy.size * per
    bar = ProgressBar(not args.quiet, total * t_total, desc="chaos-map")
    try:  # a bad value of the first point fails in chaos_map, once, before the workers
        ds = chaos_map(build, gx, gy, t_total=t_total, dt_orth=args.dt_orth, solver=solver,
                       x_name=x_name, y_name=y_name, samples=samples, seed=args.seed,
                       level=level, workers=args.workers,
                       progress=lambda done, n: bar(done * t_total))
    finally:
        bar.close()
    for name in (x_name, y_name):
        ds[name].attrs["units"] = AXES[name]
    if samples is not None and ds.sizes["component"] == len(_STATE):
        ds = ds.assign_coords(component=list(_STATE))
    lam = ds["lambda_max"].values
    overall = float(chaotic_fraction(lam.reshape(-1), level))
    settings = {"x": args.x, "y": args.y, "t_total": t_total, "dt_orth": args.dt_orth,
                "workers": args.workers, "level": level, "samples": samples,
                "seed": args.seed if samples else None,
                "start": "surface" if samples else ("hanging_kick" if "energy" in names
                                                    else "initial state")}
    meta = metadata(source_inputs(cfg, args, solver, settings),
                    {"failed_points": int(np.isnan(lam).sum()), "chaotic_fraction": overall,
                     "level": level})
    import json

    ds.attrs["metadata_json"] = json.dumps(meta, default=str)
    with Transaction() as tx:
        write_netcdf(tx.path(out), ds)
        fig = new_figure((7.5, 5.6))
        ax = fig.subplots()
        if samples is None:
            plot_chaos_map(ds, ax=ax, level=level)
            title = f"Finite-time largest Lyapunov exponent over {t_total:g} s"
        else:
            plot_chaos_map(ds, ax=ax, variable="chaotic_fraction", level=0.5)
            title = (f"Fraction of {samples} states a cell with $\\lambda_{{max}}$ > "
                     f"{level:.3g} 1/s over {t_total:g} s")
        fig.suptitle(f"{title}: {cfg.source}", fontsize="medium")
        save_figure(fig, tx.path(fig_path, name="--figure"), fmt, png_metadata(meta))
    if args.quiet:
        return

    def most(a: Any, f: Any) -> str:
        return f"{f(a):.3g}" if np.isfinite(a).any() else "-"

    failed = int(np.isnan(lam).sum())
    cells = f"{gx.size * gy.size} cells x {samples} states" if samples else f"{total} points"
    print(f"{cells}, {t_total:g} s each: lambda_max from {most(lam, np.nanmin)} to "
          f"{most(lam, np.nanmax)} 1/s; {overall:.0%} above the level {level:.3g} 1/s"
          + (f"; {failed} failed" if failed else ""))
    unit = AXES[y_name]
    share = ds["chaotic_fraction"].values if samples else (lam > level).astype(float)
    for j, xv in enumerate(gx):
        column = share[:, j]
        above = np.flatnonzero(column > 0)
        onset = f"{gy[above[0]]:.4g} {unit}" if above.size else "-"
        peak = (f"largest fraction {most(column, np.nanmax)}" if samples
                else f"max {most(lam[:, j], np.nanmax)} 1/s")
        what = "with a chaotic state" if samples else "above the level"
        print(f"  {x_name} = {xv:8.4g} {AXES[x_name]}: first {y_name} {what} {onset}, "
              f"{peak}")
    print(f"wrote {out}, {fig_path}")
