"""``spatial-pendulum animate RUN.csv|RUN.nc|CONFIG --out anim.mp4|anim.gif
[--html anim.html]``: the pendulum in 3-D, as a video and as a self-contained
page."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "animate",
        help="animate a run in 3-D: MP4 or GIF video, and/or a self-contained HTML page",
        description="Draw the fixed axis and both rods of a run in 3-D (from the model's "
        "kinematics), with a fading trace of the tip and the time and energy error in a "
        "corner. SOURCE is a run file written by simulate (.csv or .nc, whose metadata "
        "gives the pendulum) or a configuration (.toml, simulated first). --out writes "
        "a video (.mp4 through the ffmpeg of the imageio-ffmpeg package, .gif through "
        "Pillow); --html writes one HTML file with every script inlined (no server, no "
        "network): the 3-D view with play/pause and a time slider, linked to plots of "
        "the angles, the rates and the energy error.",
    )
    p.add_argument("source", metavar="SOURCE",
                   help="run file of simulate (.csv or .nc) or configuration (.toml)")
    p.add_argument("--out", metavar="VIDEO",
                   help="video file: .mp4 or .gif (the extension sets the format)")
    p.add_argument("--html", metavar="PAGE", help="self-contained page: .html")
    p.add_argument("--fps", type=float, default=25.0,
                   help="frames per second of the video (default 25)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="simulated seconds per second of playback (default 1: real time)")
    p.add_argument("--trace", type=float, default=1.0,
                   help="seconds of the tip's path that stay visible, fading (default 1; "
                   "0: none)")
    p.add_argument("--size", default="640x480", metavar="WxH",
                   help="size of the video's frames in pixels (default 640x480)")
    p.add_argument("--azimuth", type=float, default=35.0,
                   help="camera azimuth in degrees, from +x0 towards +y0 (default 35)")
    p.add_argument("--elevation", type=float, default=20.0,
                   help="camera elevation in degrees above the x0-y0 plane (default 20)")
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    from spatial_pendulum.cli.orbits import add_orbit_options

    add_orbit_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    import sys

    from spatial_pendulum.cli.orbits import orbit_of
    from spatial_pendulum.reports.animation import animate, describe, parse_size

    result = animate(args.source, orbit=orbit_of(args), out=args.out, html=args.html,
                     force=args.force, fps=args.fps, speed=args.speed, trace=args.trace,
                     size=parse_size(args.size), azimuth=args.azimuth,
                     elevation=args.elevation,
                     progress=not args.quiet and sys.stderr.isatty())
    for note in result.source.notes:
        print(f"spatial-pendulum: note: {note}", file=sys.stderr)
    if not args.quiet:
        for line in describe(result):
            print(line)
