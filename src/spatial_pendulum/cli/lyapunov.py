"""``spatial-pendulum lyapunov CONFIG|--preset NAME --json FILE``: the Lyapunov
spectrum of a configuration (Benettin's method), its error and pair sums.

The options that every chaos command shares (``CONFIG | --preset NAME``, the solver
overrides, ``--force``, ``--quiet``) are added by :func:`add_source` and read by
:func:`load_source` and :func:`solver_of`, here, for ``poincare``, ``divergence``
and ``chaos-map`` too.
"""

from __future__ import annotations

import argparse
from typing import Any

#: The presets of :mod:`spatial_pendulum.io.cases`, for the help text (importing
#: the module would import numba; tests/test_chaos_cli.py checks that they agree).
PRESET_NAMES = ("seed", "double-mathematical", "double-physical", "tilted")


def add_source(p: argparse.ArgumentParser) -> None:
    """CONFIG or --preset NAME, the solver overrides, --force and --quiet."""
    p.add_argument("config", nargs="?", metavar="CONFIG",
                   help="TOML run configuration: its bodies, model, [initial] state and "
                   "[solver] method and options (not its t_end or output_dt); or --preset")
    p.add_argument("--preset", metavar="NAME",
                   help="a preset instead of CONFIG: " + ", ".join(PRESET_NAMES)
                   + " (README, 'Presets')")
    # any method of integrate.SOLVERS, checked by make_solver when the solver is made
    # (no list here: the registry is the one, and importing it would import numba)
    p.add_argument("--method", metavar="METHOD",
                   help="integrate with this method instead of the configuration's, any "
                   "[solver] method of a configuration (dop853, rk4, vern9, ...; with its "
                   "default options unless --rtol/--atol or --dt are given)")
    p.add_argument("--rtol", type=float, help="relative tolerance of an adaptive method "
                   "(replaces the configuration's)")
    p.add_argument("--atol", type=float, help="absolute tolerance of an adaptive method "
                   "(replaces the configuration's)")
    p.add_argument("--dt", type=float, help="step [s] of a fixed-step method (replaces the "
                   "configuration's)")
    p.add_argument("--force", action="store_true",
                   help="replace existing output files (regular files only)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")


def load_source(args: argparse.Namespace) -> Any:
    """The RunConfig of CONFIG or --preset (one-line ConfigError otherwise)."""
    from spatial_pendulum.io.cases import load

    return load(args.config, args.preset)


def solver_of(cfg: Any, args: argparse.Namespace, t_total: float) -> Any:
    """The solver: the configuration's method and options, or --method, with the
    tolerances or step given on the command line replacing the configuration's."""
    from spatial_pendulum.simulation.simulate import solver_for

    options = {k: v for k, v in cfg.solver.items() if k not in ("method", "t_end", "output_dt")}
    method = cfg.solver["method"]
    if args.method is not None and args.method != method:
        method, options = args.method, {}
    for key in ("rtol", "atol", "dt"):
        if getattr(args, key) is not None:
            options[key] = getattr(args, key)
    return solver_for(method, t_total, **options)


def source_inputs(cfg: Any, args: argparse.Namespace, solver: Any,
                  settings: dict[str, Any]) -> dict[str, Any]:
    """The inputs of a chaos command's metadata: the configuration as written, the
    preset's name, the solver used and the command's settings."""
    return {"config": cfg.inputs(), "preset": args.preset, "source": cfg.source,
            "command": args.command, "solver": {"method": solver.name, **solver.options()},
            "settings": settings}


def positive(name: str, value: float) -> float:
    """``value`` > 0 and finite, or a one-line ConfigError naming the option."""
    import math

    from spatial_pendulum.errors import ConfigError

    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "lyapunov",
        help="Lyapunov spectrum (Benettin's method), its error and pair sums",
        description="Integrate the configuration's initial state with k tangent vectors "
        "(the Jacobian of the compiled equations), re-orthonormalised by QR every --dt-orth "
        "seconds, and print the Lyapunov exponents [1/s] in descending order with their "
        "blocking error (the standard error of the mean of the local rates over blocks "
        "of QR intervals, the longest blocks that leave 8) and the pair sums "
        "lambda_i + lambda_(n+1-i), which vanish for this Hamiltonian flow. A positive "
        "largest exponent well above its error means "
        "chaos; a regular orbit's exponents decay to 0 like ln(t)/t.",
    )
    add_source(p)
    p.add_argument("--json", metavar="FILE",
                   help='write {"exponents", "pair_sums", "t_total", "error"} [1/s, s], the '
                   "units, the settings and the metadata block")
    p.add_argument("--out", metavar="FIG",
                   help="figure of the convergence curve: .png, .pdf or .svg")
    p.add_argument("--t-total", type=float, default=1000.0, metavar="S",
                   help="averaging time [s] (default 1000)")
    p.add_argument("--t-transient", type=float, default=0.0, metavar="S",
                   help="time [s] integrated first and left out of the average (default 0)")
    p.add_argument("--dt-orth", type=float, default=1.0, metavar="S",
                   help="time [s] between two QR re-orthonormalisations (default 1)")
    p.add_argument("--k", type=int, default=None,
                   help="number of exponents, 1 to 4 (default 4, the whole spectrum)")
    p.add_argument("--two-trajectory", action="store_true",
                   help="also compute the largest exponent from two trajectories 1e-9 apart, "
                   "renormalised (a cross-check of lambda_1)")
    p.add_argument("--indicators", action="store_true",
                   help="also compute SALI and GALI_2 .. GALI_4 (all of them, whatever "
                   "--k; deviation vectors normalised every --dt-orth, stopped below 1e-12: "
                   "exponentially fast for chaos, power laws for a torus) and the 0-1 test "
                   "of theta_dot sampled every --dt-orth (K near 0 regular, near 1 chaotic; "
                   "it needs --t-total / --dt-orth >= 100 samples, checked before any "
                   'work); in the JSON\'s "indicators"')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    from spatial_pendulum.chaos import lyapunov_spectrum, max_lyapunov
    from spatial_pendulum.cli._process import Stages
    from spatial_pendulum.io.output import (
        Transaction,
        check_output_path,
        metadata,
        png_metadata,
        write_json,
    )
    from spatial_pendulum.model.compiled import Model

    fmt = None
    if args.out is not None:
        from spatial_pendulum.viz.common import figure_format

        fmt = figure_format(args.out)
    cfg = load_source(args)
    t_total = positive("--t-total", args.t_total)
    if args.indicators:  # the 0-1 test's least length, before the spectrum runs
        from spatial_pendulum.chaos import zero_one_samples

        zero_one_samples(t_total, args.dt_orth, names=("--t-total", "--dt-orth"))
    solver = solver_of(cfg, args, t_total)
    json_path = check_output_path(args.json, name="--json") if args.json else None
    fig_path = check_output_path(args.out) if args.out else None
    system = Model(cfg.params).system()
    stages = Stages(None, enabled=not args.quiet, desc="lyapunov")
    try:
        stages("lyapunov spectrum")
        spec = lyapunov_spectrum(system, cfg.y0, t_total=t_total, t_transient=args.t_transient,
                                 dt_orth=args.dt_orth, solver=solver, k=args.k)
        two = None
        if args.two_trajectory:
            stages("two trajectories")
            two = max_lyapunov(system, cfg.y0, t_total=t_total, t_transient=args.t_transient,
                               solver=solver)
        indicators = None
        if args.indicators:
            stages("SALI, GALI and the 0-1 test")
            indicators = _indicators(system, cfg.y0, t_total, args, solver)
    finally:
        stages.close()
    settings = {"t_total": t_total, "t_transient": args.t_transient, "dt_orth": args.dt_orth,
                "k": args.k, "two_trajectory": bool(args.two_trajectory),
                "indicators": bool(args.indicators)}
    meta = metadata(source_inputs(cfg, args, solver, settings))
    record: dict[str, Any] = spec.to_dict()
    if two is not None:
        record["max_lyapunov_two_trajectory"] = two
    if indicators is not None:
        record["indicators"] = {"sali": indicators[0].to_dict(),
                                "gali": [g.to_dict() for g in indicators[1]],
                                "zero_one": {"observable": "theta_dot",
                                             **indicators[2].to_dict()}}
    record["units"] = {"exponents": "1/s", "pair_sums": "1/s", "error": "1/s", "t_total": "s",
                       "max_lyapunov_two_trajectory": "1/s"}
    record["settings"] = _plain(spec.settings)
    record["metadata"] = meta
    with Transaction() as tx:
        if json_path is not None:
            write_json(tx.path(json_path, name="--json"), record)
        if fig_path is not None and fmt is not None:
            from spatial_pendulum.viz.chaos import figure, plot_convergence
            from spatial_pendulum.viz.common import save_figure

            fig, ax = figure(f"Lyapunov exponents of {cfg.source}: convergence over "
                             f"{spec.t_total:g} s",
                             f"{solver.name}: {_options(solver)}; QR every "
                             f"{spec.settings['dt_orth']:g} s; error: blocking")
            plot_convergence(spec, ax=ax)
            save_figure(fig, tx.path(fig_path), fmt, png_metadata(meta))
    if args.quiet:
        return
    err = ", ".join(f"{e:.2g}" for e in spec.error)
    print(f"Lyapunov exponents [1/s] over {spec.t_total:g} s: "
          + ", ".join(f"{v:.6g}" for v in spec.exponents) + f" (error {err})")
    if spec.pair_sums.size:
        print("pair sums [1/s]: " + ", ".join(f"{v:.3g}" for v in spec.pair_sums)
              + f"; sum {spec.sum:.3g}")
    if two is not None:
        print(f"two-trajectory largest exponent: {two:.6g} 1/s")
    if indicators is not None:
        for ind in (indicators[0], *indicators[1]):
            end = (f"below {ind.threshold:g} at t = {ind.t[-1]:g} s" if ind.stopped
                   else f"{ind.final:.3g} at t = {ind.t[-1]:g} s")
            print(f"{ind.name}: {end}")
        print(f"0-1 test of theta_dot (every {args.dt_orth:g} s): K = {indicators[2].K:.3f}")
    written = [str(p) for p in (json_path, fig_path) if p is not None]
    if written:
        print("wrote " + ", ".join(written))


def _indicators(system: Any, y0: Any, t_total: float, args: argparse.Namespace,
                solver: Any) -> tuple[Any, list[Any], Any]:
    """SALI, GALI_2 .. GALI_n and the 0-1 test of theta_dot over the run."""
    from spatial_pendulum.chaos import gali, sali, zero_one_of_orbit

    common = {"t_total": t_total, "dt": args.dt_orth, "t_transient": args.t_transient,
              "solver": solver}
    s = sali(system, y0, **common)
    g = [gali(system, y0, k, **common) for k in range(2, system.n + 1)]
    z = zero_one_of_orbit(system, y0, component=2, **common)
    return s, g, z


def _options(solver: Any) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in solver.options().items()
                     if k in ("rtol", "atol", "dt"))


def _plain(value: Any) -> Any:
    """Mappings (read-only ones too) and tuples as plain JSON data."""
    from collections.abc import Mapping

    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value
