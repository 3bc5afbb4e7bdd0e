"""``spatial-pendulum identify CONFIG DATA [--fit NAMES] [--json FILE]``: fit masses,
centres of mass, moments and friction of CONFIG's model to a recorded run DATA (CSV
or NetCDF: t, theta, phi and, where recorded, theta_dot, phi_dot) by least squares
on the forward sensitivities, with the covariance and the parameters that the
record does not determine. ``docs/identify.md`` explains every step."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "identify",
        help="fit masses, centres of mass, moments and friction to a recorded run",
        description="Fit the parameters named by --fit of CONFIG's model to the recorded "
        "run DATA by least squares (scipy's least_squares; its Jacobian the forward "
        "sensitivities integrated with the run), the model started at the record's "
        "first sample. Prints each estimate with its standard error, or 'not "
        "determined' with advice on the experiment that would determine it.",
    )
    p.add_argument("config", help="TOML run configuration: the model, the initial guess "
                   "of every fitted number, [joints] friction and the [solver]")
    p.add_argument("run", metavar="DATA",
                   help="the record: CSV or NetCDF with columns t, theta, phi [s, rad] and "
                   "optionally theta_dot, phi_dot [rad/s]")
    p.add_argument("--fit", default="joints.b1,joints.b2", metavar="NAMES",
                   help="comma-separated parameters to fit (default joints.b1,joints.b2): "
                   "body1.mass, body1.com, body1.inertia_z, body2.mass, body2.com, "
                   "body2.inertia[0..2], model.g, joints.b1, joints.b2, joints.coulomb1, "
                   "joints.coulomb2, initial.theta, initial.phi, initial.theta_dot, "
                   "initial.phi_dot, ...")
    p.add_argument("--fit-initial", action="store_true",
                   help="fit the initial state too (initial.*), so that the noise of the "
                   "record's first sample does not bias the fit")
    p.add_argument("--noise", default=None, metavar="C=S,...",
                   help="standard deviation of each channel of the record, e.g. "
                   "theta=1e-3,phi=1e-3 (default: equal in all, estimated)")
    p.add_argument("--max-evaluations", type=int, default=100, metavar="N",
                   help="most evaluations of the residuals, each a run with its "
                   "sensitivities (default 100)")
    p.add_argument("--rcond", type=float, default=1e-6,
                   help="relative singular value below which a direction counts as not "
                   "determined (default 1e-6)")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON")
    p.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run)


def _noise(text: str | None) -> dict[str, float] | None:
    from spatial_pendulum.errors import ParameterError

    if text is None:
        return None
    out: dict[str, float] = {}
    for item in (s.strip() for s in text.split(",")):
        name, eq, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ParameterError(f"--noise must be CHANNEL=STD,... (e.g. theta=1e-3), got "
                                 f"{item!r}") from None
        if not eq:
            raise ParameterError(f"--noise must be CHANNEL=STD,... (e.g. theta=1e-3), got "
                                 f"{item!r}")
    return out


def run(args: argparse.Namespace) -> None:
    from spatial_pendulum.analysis.identify import identify
    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.io.output import Transaction, check_output_path, metadata, write_json

    json_path = check_output_path(args.json, name="--json") if args.json else None
    cfg = load_config(args.config)
    result = identify(cfg, args.run, args.fit, fit_initial=args.fit_initial,
                      noise=_noise(args.noise), rcond=args.rcond,
                      max_evaluations=args.max_evaluations)
    if json_path is not None:
        record: dict[str, Any] = result.to_dict()
        record["metadata"] = metadata({"config": cfg.inputs(), "data": str(args.run),
                                       "fit": args.fit, "fit_initial": args.fit_initial,
                                       "noise": args.noise,
                                       "rcond": args.rcond,
                                       "max_evaluations": args.max_evaluations})
        with Transaction() as tx:
            write_json(tx.path(json_path, name="--json"), record)
    if not args.quiet:
        print("\n".join(result.lines()))
        if json_path is not None:
            print(f"wrote {json_path}")
