"""``spatial-pendulum poincare CONFIG|--preset NAME --out FIG``: the Poincaré section
phi = 0 (phi_dot > 0) of orbits on the configuration's energy surface."""

from __future__ import annotations

import argparse
import math
from typing import Any

#: Formats of --data by extension.
DATA_FORMATS = {".csv": "csv", ".nc": "netcdf"}
#: The columns of --data.
COLUMNS = ("orbit", "t", "theta", "phi", "theta_dot", "phi_dot", "p_theta", "p_phi", "energy")


def register(sub: argparse._SubParsersAction) -> None:
    from spatial_pendulum.cli.lyapunov import add_source

    p = sub.add_parser(
        "poincare",
        help="Poincare section phi = 0, phi_dot > 0 of orbits on one energy surface",
        description="Integrate --orbits orbits on the energy surface of the configuration's "
        "initial state (the first orbit is that state, the others are drawn uniformly over "
        "the section's plane (theta, p_theta), at the configuration's p_theta where it is "
        "conserved: a vertical fixed axis) for --t-total seconds each, locate their "
        "crossings of phi = 0 (mod 2 pi) with phi_dot > 0 on the solver's dense output and "
        "plot them in the canonical plane (theta, p_theta). A regular orbit crosses on a "
        "closed curve (box-counting dimension about 1), a chaotic one scatters over an "
        "area (about 2); it is printed per orbit where the orbit has the 4096 crossings "
        "that 4 grid sizes (4 to 32 boxes a side) need.",
    )
    add_source(p)
    p.add_argument("--out", required=True, metavar="FIG",
                   help="figure of the section: .png, .pdf or .svg (the extension sets "
                   "the format)")
    p.add_argument("--data", metavar="FILE",
                   help="also write the crossings: FILE.csv or FILE.nc (columns "
                   + ", ".join(COLUMNS) + ")")
    p.add_argument("--orbits", type=int, default=12, metavar="N",
                   help="number of orbits (default 12)")
    p.add_argument("--t-total", type=float, default=500.0, metavar="S",
                   help="integration time of each orbit [s] (default 500)")
    p.add_argument("--energy", type=float, default=None, metavar="J",
                   help="energy of the orbits [J] (default: the initial state's; with "
                   "another energy every orbit is drawn)")
    p.add_argument("--p-theta", default=None, metavar="P|free",
                   help="p_theta of the drawn orbits [kg m^2/s], or 'free' to draw it too "
                   "(default: the initial state's on a vertical axis, where it is "
                   "conserved; free elsewhere)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the random initial conditions (default 0)")
    p.set_defaults(func=run)


def data_format(path: str) -> str:
    from pathlib import Path

    from spatial_pendulum.errors import ConfigError

    fmt = DATA_FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise ConfigError(f"--data must end in .csv or .nc (the format follows the "
                          f"extension), got {path!r}")
    return fmt


def p_theta_option(text: str | None) -> float | None:
    """--p-theta: a number, or None for 'free' (and when not given)."""
    from spatial_pendulum.errors import ConfigError

    if text is None or text == "free":
        return None
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"--p-theta must be a number [kg m^2/s] or 'free', got "
                          f"{text!r}") from None
    if not math.isfinite(value):
        raise ConfigError(f"--p-theta must be finite, got {text!r}")
    return value


def initial_states(model: Any, cfg: Any, args: argparse.Namespace) -> tuple[Any, float,
                                                                              float | None]:
    """The orbits' initial states, their energy and the fixed p_theta (or None)."""
    import numpy as np

    from spatial_pendulum.chaos.poincare import section_states
    from spatial_pendulum.errors import ConfigError, SolverError

    energy = model.energy(cfg.y0) if args.energy is None else args.energy
    p_theta = p_theta_option(args.p_theta)
    if args.p_theta is None and model.p_theta_conserved:
        p_theta = model.p_theta(cfg.y0)
    # the initial state is orbit 0 unless the energy or p_theta is set otherwise
    own = args.energy is None and (args.p_theta is None or args.p_theta == "free")
    drawn = args.orbits - 1 if own else args.orbits
    states = [np.asarray(cfg.y0, dtype=float)] if own else []
    if drawn > 0:
        try:
            states += list(section_states(model, energy, drawn, p_theta=p_theta,
                                          seed=args.seed))
        except SolverError:
            raise  # the budget's refusal, which names the command and --orbits
        except ValueError as exc:
            raise ConfigError(f"poincare: {exc}") from None
    return np.array(states), float(energy), p_theta


def run(args: argparse.Namespace) -> None:
    import numpy as np

    from spatial_pendulum.chaos.poincare import (
        canonical_coordinates,
        orbit_dimensions,
        p_theta_bound,
        poincare_section,
        wrapped_theta,
    )
    from spatial_pendulum.cli.lyapunov import load_source, positive, solver_of, source_inputs
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.io.output import (
        Transaction,
        check_netcdf_backend,
        check_output_path,
        metadata,
    )
    from spatial_pendulum.model.compiled import Model, evaluate_invariants
    from spatial_pendulum.simulation.simulate import ProgressBar
    from spatial_pendulum.viz.common import figure_format

    fmt = figure_format(args.out)
    dfmt = data_format(args.data) if args.data else None
    if args.orbits < 1:
        raise ConfigError(f"--orbits must be >= 1, got {args.orbits}")
    cfg = load_source(args)
    t_total = positive("--t-total", args.t_total)
    solver = solver_of(cfg, args, t_total)
    fig_path = check_output_path(args.out)
    data_path = check_output_path(args.data, name="--data") if args.data else None
    if dfmt == "netcdf":
        check_netcdf_backend()
    model = Model(cfg.params)
    states, energy, p_theta = initial_states(model, cfg, args)
    bar = ProgressBar(not args.quiet, len(states) * t_total, desc="poincare")
    try:
        section = poincare_section(model.system(), states, t_total=t_total, solver=solver,
                                   progress=lambda done, total: bar(done * t_total))
    finally:
        bar.close()
    cc = canonical_coordinates(model, section.y)
    plane = np.c_[wrapped_theta(section.y), cc[:, 2]]
    bound = p_theta_bound(model, energy)
    dims = orbit_dimensions(plane, section.orbit, ((-math.pi, math.pi), (-bound, bound)),
                            n_orbits=section.n_orbits)
    E, _ = evaluate_invariants(np.array(section.y), model.p)
    d_energy = float(np.max(np.abs(E - energy), initial=0.0))
    residual = float(np.max(np.abs(section.residual()), initial=0.0))
    settings = {**section.settings(), "energy": energy, "p_theta": p_theta, "seed": args.seed,
                "initial_states": section.initial_states.tolist()}
    meta = metadata(source_inputs(cfg, args, solver, settings),
                    {"crossings": len(section),
                     # null for an orbit with too few crossings for 4 grid sizes
                     "box_counting_dimension": [None if math.isnan(d) else d
                                                for d in dims.tolist()],
                     "max_energy_error": d_energy, "max_surface_residual": residual})
    with Transaction() as tx:
        _figure(section, plane, cfg, energy, p_theta, dims, tx.path(fig_path), fmt, meta)
        if data_path is not None:
            columns = {"orbit": section.orbit, "t": section.t,
                       **{name: section.y[:, i] for i, name in
                          enumerate(("theta", "phi", "theta_dot", "phi_dot"))},
                       "p_theta": cc[:, 2], "p_phi": cc[:, 3], "energy": E}
            _write_data(tx.path(data_path, name="--data"), dfmt, columns, meta)
    if args.quiet:
        return
    conserved = f", p_theta = {p_theta:.6g} kg m^2/s" if p_theta is not None else ""
    shown = 0.0 if abs(energy) < 1e-12 else energy
    print(f"{len(section)} crossings of phi = 0 (phi_dot > 0) by {section.n_orbits} orbits "
          f"over {t_total:g} s at E = {shown:.6g} J{conserved}")
    for i, (n, d) in enumerate(zip(section.counts(), dims, strict=True)):
        print(f"  orbit {i:3d}: {n:6d} crossings"
              + ("" if math.isnan(d) else f", box-counting dimension {d:.2f}"))
    print(f"surface residual |phi mod 2 pi| <= {residual:.2e} rad, energy error <= "
          f"{d_energy:.2e} J")
    print("wrote " + ", ".join(str(p) for p in (fig_path, data_path) if p is not None))


def _figure(section: Any, plane: Any, cfg: Any, energy: float, p_theta: float | None,
            dims: Any, path: Any, fmt: str, meta: dict[str, Any]) -> None:
    import numpy as np

    from spatial_pendulum.io.config import PENDULUM_SECTIONS
    from spatial_pendulum.io.output import png_metadata
    from spatial_pendulum.viz.chaos import figure, plot_section
    from spatial_pendulum.viz.common import caption_text, run_caption, save_figure

    fixed = f", $p_\\theta$ = {p_theta:.4g} kg m$^2$/s" if p_theta is not None else ""
    energy = 0.0 if abs(energy) < 1e-12 else energy  # E = 0 up to rounding: 0
    finite = dims[np.isfinite(dims)]
    dim = (f"; box-counting dimension per orbit {finite.min():.2f} to {finite.max():.2f}"
           if finite.size else "")
    inputs = {k: v for k, v in cfg.inputs().items() if k in PENDULUM_SECTIONS}
    fig, ax = figure(f"Poincaré section $\\varphi$ = 0, $\\dot\\varphi$ > 0 of {cfg.source}: "
                     f"{len(section)} crossings of {section.n_orbits} orbits",
                     caption_text([*run_caption(inputs),
                                   f"$E$ = {energy:.6g} J{fixed}, {section.t_total:g} s per "
                                   f"orbit{dim}"], width=110),
                     figsize=(7.5, 6.2))
    plot_section(section, coords=plane, ax=ax)
    save_figure(fig, path, fmt, png_metadata(meta))


def _write_data(path: Any, fmt: str | None, columns: dict[str, Any],
                meta: dict[str, Any]) -> None:
    import json

    from spatial_pendulum.io.output import write_csv, write_netcdf

    if fmt == "csv":
        write_csv(path, columns)
        return
    import xarray as xr

    units = {"t": "s", "theta": "rad", "phi": "rad", "theta_dot": "rad/s", "phi_dot": "rad/s",
             "p_theta": "kg m^2/s", "p_phi": "kg m^2/s", "energy": "J"}
    ds = xr.Dataset({name: ("crossing", values, {"units": units[name]} if name in units else {})
                     for name, values in columns.items()},
                    attrs={"metadata_json": json.dumps(meta, default=str)})
    write_netcdf(path, ds)
