"""``spatial-pendulum divergence CONFIG|--preset NAME --out FIG``: the separation of
two trajectories started 1e-9 apart, on a log scale, and the predictability time."""

from __future__ import annotations

import argparse
import math


def register(sub: argparse._SubParsersAction) -> None:
    from spatial_pendulum.cli.lyapunov import add_source

    p = sub.add_parser(
        "divergence",
        help="separation of two trajectories started --d0 apart, predictability time",
        description="Integrate the configuration's initial state and a state --d0 from it "
        "(Euclidean norm of the state, along (1, 1, 1, 1) / 2) together for --t-total "
        "seconds, without rescaling, and plot log10 of their separation against t (the "
        "paper's 'minor variation of initial conditions'). Prints the predictability "
        "time, when the separation first reaches --threshold, and the mean growth rate "
        "ln(threshold / d0) / t_pred [1/s] up to it: near the largest Lyapunov exponent "
        "in a chaotic region; a regular orbit's separation grows only like t.",
    )
    add_source(p)
    p.add_argument("--out", required=True, metavar="FIG",
                   help="figure of the separation: .png, .pdf or .svg (the extension sets "
                   "the format)")
    p.add_argument("--json", metavar="FILE",
                   help='also write {"t", "log10_separation", "d0", "threshold", '
                   '"predictability_time", "growth_rate"} with the units and the metadata')
    p.add_argument("--t-total", type=float, default=30.0, metavar="S",
                   help="duration [s] (default 30)")
    p.add_argument("--d0", type=float, default=1e-9,
                   help="initial separation (default 1e-9)")
    p.add_argument("--threshold", type=float, default=1e-2,
                   help="separation that ends predictability (default 1e-2)")
    p.add_argument("--output-dt", type=float, default=None, metavar="S",
                   help="sample spacing of the curve [s] (default t_total / 1000)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    from spatial_pendulum.chaos import divergence
    from spatial_pendulum.cli._process import Stages
    from spatial_pendulum.cli.lyapunov import load_source, positive, solver_of, source_inputs
    from spatial_pendulum.errors import ConfigError
    from spatial_pendulum.io.output import (
        Transaction,
        check_output_path,
        metadata,
        png_metadata,
        write_json,
    )
    from spatial_pendulum.model.compiled import Model
    from spatial_pendulum.viz.chaos import figure, plot_divergence
    from spatial_pendulum.viz.common import figure_format, save_figure

    fmt = figure_format(args.out)
    cfg = load_source(args)
    t_total = positive("--t-total", args.t_total)
    d0, threshold = positive("--d0", args.d0), positive("--threshold", args.threshold)
    if d0 >= threshold:
        raise ConfigError(f"--d0 must be < --threshold = {threshold!r} (the separation that "
                          f"ends predictability), got {d0!r}")
    if args.output_dt is not None:
        positive("--output-dt", args.output_dt)
    solver = solver_of(cfg, args, t_total)
    fig_path = check_output_path(args.out)
    json_path = check_output_path(args.json, name="--json") if args.json else None
    stages = Stages(None, enabled=not args.quiet, desc="divergence")
    try:
        stages("two trajectories")
        div = divergence(Model(cfg.params).system(), cfg.y0, t_total=t_total, d0=args.d0,
                         threshold=args.threshold, output_dt=args.output_dt, solver=solver)
    finally:
        stages.close()
    t_pred = div.predictability_time
    rate = (math.log(div.threshold / div.d0) / t_pred
            if math.isfinite(t_pred) and t_pred > 0 else math.nan)
    settings = {"t_total": t_total, "d0": args.d0, "threshold": args.threshold,
                "output_dt": div.settings["output_dt"]}
    meta = metadata(source_inputs(cfg, args, solver, settings),
                    {"predictability_time": t_pred, "growth_rate": rate})
    reached = (f"predictability time {t_pred:.4g} s, growth rate {rate:.4g} 1/s"
               if math.isfinite(t_pred) else
               f"threshold {div.threshold:g} not reached in {t_total:g} s")
    with Transaction() as tx:
        fig, ax = figure(f"Divergence of two trajectories {div.d0:g} apart: {cfg.source}",
                         f"{reached}; {solver.name}; separation: Euclidean norm of the state "
                         "(rad and rad/s)")
        plot_divergence(div, ax=ax)
        save_figure(fig, tx.path(fig_path), fmt, png_metadata(meta))
        if json_path is not None:
            write_json(tx.path(json_path, name="--json"), {
                "t": div.t.tolist(), "log10_separation": div.log10_separation.tolist(),
                "d0": div.d0, "threshold": div.threshold, "predictability_time": t_pred,
                "growth_rate": rate,
                "units": {"t": "s", "predictability_time": "s", "growth_rate": "1/s"},
                "metadata": meta})
    if args.quiet:
        return
    final = float(div.log10_separation[-1])
    print(f"{reached}; separation at {t_total:g} s: 10^{final:.3g}")
    print("wrote " + ", ".join(str(p) for p in (fig_path, json_path) if p is not None))
