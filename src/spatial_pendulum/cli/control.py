"""``spatial-pendulum control CONFIG --out DIR [--json FILE]``: from the model to a
stabilised inverted pendulum. Linearise about the equilibrium of ``[control]`` with
the torque of joint 1 as input, check A and B against finite differences, test
controllability, design the LQR (python-control), and simulate on the nonlinear
pendulum, within the ``[torque] limit``: a disturbance rejected by the LQR, and the
energy-based swing-up from ``[control] start`` that hands over to the LQR near the
top (an event of the integration layer). ``docs/control.md`` explains every step."""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "control",
        help="linearise, design an LQR and swing the pendulum up (Furuta pendulum)",
        description="Linearise the pendulum about the equilibrium of [control] (default: "
        "inverted) with the torque on joint 1 as input, check A and B against finite "
        "differences, test controllability, design the LQR with the weights of [control] "
        "(python-control), and simulate it on the nonlinear pendulum with the friction of "
        "[joints] and the command limit (the torque limit of [torque], or with a [motor] "
        "its voltage limit): the LQR rejecting an impulse of "
        "[control] disturbance rad/s on phi_dot, and the energy-based swing-up from "
        "[control] start, with the arm kept within [control] arm_travel, handed to the LQR "
        "within [control] switch_angle degrees of the top. Writes the figures (angles, "
        "rates, torque), the swing-up's samples swing_up.csv and the JSON report; a "
        "swing-up that fails within the limits exits with status 3 and writes nothing.",
    )
    p.add_argument("config", help="TOML run configuration (the [control] section: "
                   "docs/control.md; defaults without it)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for the figures swing_up.png and disturbance.png and the "
                   "samples swing_up.csv")
    p.add_argument("--json", metavar="FILE",
                   help="write the design and the results as JSON (A, B, K, the closed "
                   "loop's eigenvalues, the swing-up's success and time to upright)")
    p.add_argument("--format", choices=("png", "pdf", "svg"), default="png",
                   help="format of the figures (default: png)")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run)


def _table(r: dict[str, Any]) -> str:
    eq = r["equilibrium"]
    ev = ", ".join(f"{re:.4g}{im:+.4g}j" if im else f"{re:.4g}"
                   for re, im in r["closed_loop_eigenvalues"])
    lines = [
        f"equilibrium {eq['name']} (phi = {eq['phi']:.6g} rad); A, B against finite "
        f"differences: {r['finite_difference_error']['A']:.1e}, "
        f"{r['finite_difference_error']['B']:.1e}; controllability rank "
        f"{r['controllability_rank']} of 4",
        "K = [" + ", ".join(f"{k:.6g}" for k in r["K"][0]) + f"] ({r['units']['K']})",
        f"closed loop eigenvalues: {ev} 1/s ({'stable' if r['stable'] else 'UNSTABLE'})",
    ]
    unit = r["units"]["command"]  # V with a [motor], N m without
    d = r["disturbance"]
    rec = d["time_to_recover"]
    lines.append(
        f"disturbance {d['impulse_phi_dot']:g} rad/s on phi_dot at t = {d['time']:g} s: "
        + (f"rejected, upright again from t = {rec:.4g} s" if d["rejected"] else "NOT rejected")
        + f", max |u| {d['max_command']:.4g} {unit}")
    s = r["swing_up"]
    if s["success"] is not None:
        lim = r["command_limit"]
        lines.append(
            f"swing-up: upright from t = {s['time_to_upright']:.4g} s "
            + (f"(planned, {s['plan_intervals']} intervals; the inverted LQR from "
               if s["method"] == "plan" else "(in the LQR's cone from ")
            + f"{s['switch_time']:.4g} s), max |u| {s['max_command']:.4g} {unit}"
            + (f" (limit {lim:g})" if lim is not None else "")
            + (f", max torque {s['max_torque']:.4g} N m" if unit != "N m" else "")
            + f", arm travel used {s['arm_travel_used']:.4g} rad of {s['arm_travel']:g}"
            + f" (max |theta| {s['max_abs_theta']:.4g} rad)"
            + f", energy balance error {s['energy_balance_error']:.2e} J")
    if "digital" in r:  # [control] sample_time: the disturbance ran in the digital loop
        g = r["digital"]
        lines.append(f"digital loop every {g['sample_time']:g} s (delay {g['delay_samples']} "
                     "samples): K_d = [" + ", ".join(f"{k:.6g}" for k in g["K_d"][0])
                     + f"], max |z| {max(g['eigenvalue_magnitudes']):.6g}"
                     + (" (stable)" if g["stable"] else " (UNSTABLE)"))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> None:
    from spatial_pendulum.io.config import load_config
    from spatial_pendulum.reports.control import output_paths, write_study

    cfg = load_config(args.config)
    files = output_paths(args.out, args.json, force=args.force, fmt=args.format)
    report = write_study(cfg, files, args.format)
    if not args.quiet:
        print(_table(report))
        print("wrote " + ", ".join(str(p) for p in files.values()))
