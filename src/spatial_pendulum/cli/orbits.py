"""``spatial-pendulum orbits CONFIG --out DIR --json FILE [--energy-max E]``: the
normal-mode families of the configuration's stable equilibrium, continued in
energy, as a bifurcation diagram and JSON.

Also the options by which ``simulate`` and ``animate`` run one orbit of that JSON
(:func:`add_orbit_options`, :func:`with_orbit`).
"""

from __future__ import annotations

import argparse
from typing import Any


def add_orbit_options(p: argparse.ArgumentParser) -> None:
    """--orbit FILE, --family NAME, --point K: a periodic orbit of the JSON of
    ``orbits`` as the run's initial state and one period as its t_end."""
    p.add_argument("--orbit", metavar="FILE",
                   help="run a periodic orbit of this JSON of spatial-pendulum orbits "
                   "instead of CONFIG's [initial] state: its state as the initial state "
                   "and one period as t_end (1000 samples; CONFIG gives the pendulum and "
                   "the solver, and must be the pendulum of the file)")
    p.add_argument("--family", metavar="NAME",
                   help="with --orbit: the family (its \"name\"; may be left out where the "
                   "file holds one)")
    p.add_argument("--point", type=int, metavar="K",
                   help="with --orbit: the index of the orbit in the family's \"points\" "
                   "(0 first)")


def orbit_of(args: argparse.Namespace) -> Any:
    """The orbit that --orbit, --family and --point choose
    (:class:`~spatial_pendulum.io.orbitfile.OrbitPoint`), or None without --orbit;
    one-line ConfigError for --family or --point without --orbit, or --orbit
    without --point."""
    from spatial_pendulum.errors import ConfigError

    if args.orbit is None:
        given = [o for o, v in (("--family", args.family), ("--point", args.point))
                 if v is not None]
        if given:
            verb = "choose" if len(given) > 1 else "chooses"
            raise ConfigError(f"{' and '.join(given)} {verb} an orbit of --orbit FILE; give "
                              "--orbit too")
        return None
    if args.point is None:
        raise ConfigError("--orbit needs --point K, the index of the orbit in its family")
    from spatial_pendulum.io.orbitfile import read_orbit

    return read_orbit(args.orbit, family=args.family, point=args.point)


def with_orbit(cfg: Any, args: argparse.Namespace) -> Any:
    """``cfg``, or with ``--orbit``, ``cfg`` running that orbit for one period
    (:func:`spatial_pendulum.io.orbitfile.orbit_config`)."""
    orbit = orbit_of(args)
    if orbit is None:
        return cfg
    from spatial_pendulum.io.orbitfile import orbit_config

    return orbit_config(cfg, orbit)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "orbits",
        help="periodic-orbit families of the stable equilibrium: bifurcation diagram, JSON",
        description="Continue the nonlinear normal-mode families of the configuration's "
        "stable equilibrium (the periodic orbits that the linear normal modes grow into) "
        "in energy, up to --energy-max J above that equilibrium, with their Floquet "
        "multipliers, stability and bifurcations (fold, branch point: a multiplier +1; "
        "period doubling: -1). Writes the bifurcation diagram, period against energy "
        "(stable stretches solid, unstable dashed, bifurcations marked by kind), as "
        "DIR/bifurcation_diagram.png (.pdf or .svg with --format), and the JSON FILE: "
        "every family's points (energy above the equilibrium, period, a state on the "
        "orbit, multipliers, stability) and bifurcations. simulate and animate run an "
        "orbit of that file: --orbit FILE --family NAME --point K. The pendulum is "
        "CONFIG's; its [initial] state and [solver] are not used (the shooting "
        "integrates the tangent dynamics with DOP853 at rtol = atol = 1e-13).",
    )
    p.add_argument("config", metavar="CONFIG",
                   help="TOML run configuration: its bodies and model (no forces on the "
                   "joints)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder of the figure (created)")
    p.add_argument("--json", required=True, metavar="FILE",
                   help="JSON file of the families (units and metadata included)")
    p.add_argument("--energy-max", type=float, default=None, metavar="E",
                   help="continue the families up to this energy [J] above the stable "
                   "equilibrium (default: half the pendulum's potential range, the "
                   "highest equilibrium above the lowest; at most 10 times that range)")
    p.add_argument("--format", choices=("png", "pdf", "svg"), default="png",
                   help="format of the figure (default: png)")
    p.add_argument("--force", action="store_true",
                   help="replace existing output files (regular files only)")
    p.add_argument("--quiet", action="store_true", help="no progress or summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    from spatial_pendulum.cli._process import Stages
    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.model.compiled import Model
    from spatial_pendulum.reports.orbits import (
        check_energy_max,
        orbit_study,
        output_paths,
        write_orbits,
    )

    cfg = load_config(args.config)
    energy_max = check_energy_max(Model(cfg.params), args.energy_max)
    fig_path, json_path = output_paths(args.out, args.json, fmt=args.format, force=args.force)
    stages = Stages(None, enabled=not args.quiet, desc="orbits")
    try:
        stages("continuing the normal-mode families")
        study = orbit_study(cfg, energy_max)
    finally:
        stages.close()
    inputs = {"config": cfg.inputs(), "source": cfg.source, "command": "orbits",
              "settings": {"energy_max": energy_max, "format": args.format}}
    paths = write_orbits(study, fig_path, json_path, inputs, fmt=args.format,
                         force=args.force)
    if args.quiet:
        return
    eq = study.equilibrium
    print(f"stable equilibrium theta = {eq.theta:.6g} rad, phi = {eq.phi:.6g} rad, "
          f"E = {study.reference_energy:.6g} J; families up to {energy_max:g} J above it:")
    for fam in study.families:
        print("  " + _summary(fam, study.reference_energy))
    print("wrote " + ", ".join(str(p) for p in paths))


def _summary(fam: Any, reference: float) -> str:
    orbits = fam.orbits
    if not orbits:
        return f"{fam.name}: no orbit"
    first, last = orbits[0], orbits[-1]
    stable = sum(1 for o in orbits if o.stable)
    kinds = ", ".join(f"{b.kind.name} at {b.orbit.energy - reference:.4g} J"
                      for b in fam.bifurcations) or "no bifurcation"
    return (f"{fam.name}: {len(orbits)} orbits, period {first.period:.6g} to "
            f"{last.period:.6g} s, energy {first.energy - reference:.4g} to "
            f"{last.energy - reference:.4g} J, {stable} stable; {kinds}")
