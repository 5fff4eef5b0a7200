"""``unicyclist animate``: a run of ``simulate --out`` as a 3-D animation (HTML, mp4, gif).

The HTML page is self-contained (plotly's JavaScript inside) and opens from disk with no
network: two 3-D views, play/pause, a time slider, the playback speed and 2-D plots with
a time cursor. mp4 and gif show the same two views and three plots, at ``--fps`` frames
per second, ``--speed`` times real time.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from unicyclist.cli.checks import check_not_input, check_out_file, finite_arg
from unicyclist.errors import CommandLineError

__all__ = ["register", "run"]

FORMATS = (".html", ".mp4", ".gif")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "animate",
        help="animate a simulation run in 3-D (interactive HTML, mp4 or gif)",
        description="Animate a run written by 'unicyclist simulate --out DIR': the wheel, "
        "frame and turntable drawn from the robot's parameters, the contact track, a ground "
        "view and a view turning with the heading. HTML is interactive and self-contained; "
        "mp4 and gif play at --fps frames per second.",
    )
    p.add_argument("run", metavar="RUN", help="a 'simulate --out' folder, or its data.nc")
    p.add_argument(
        "--out",
        metavar="FILE",
        help="FILE.html, FILE.mp4 or FILE.gif (default: RUN/animation.html)",
    )
    p.add_argument(
        "--speed",
        type=finite_arg,
        default=1.0,
        metavar="X",
        help="playback speed, 1 = real time (default 1; the page can change it)",
    )
    p.add_argument(
        "--fps",
        type=finite_arg,
        default=25.0,
        metavar="N",
        help="frames per second of playback (default 25; a gif needs a divisor of 100)",
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        help="robot parameters as TOML (default: those recorded in the run)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace an --out file that 'animate' did not write",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from unicyclist.animation.timeline import SIGNATURE, load_run, timeline

    src = Path(args.run)
    out = Path(args.out) if args.out else (src if src.is_dir() else src.parent) / "animation.html"
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise CommandLineError(
            f"--out {str(out)!r}: expected a file name ending in .html, .mp4 or .gif"
        )
    check_not_input(out, {"--params": args.params, "RUN": str(src)})
    check_out_file(
        str(out),
        "--out" if args.out else "the default output",
        signature=SIGNATURE.encode("ascii"),
        force=args.force,
    )
    if suffix in (".mp4", ".gif"):
        from unicyclist.animation.video import check_video_rate

        check_video_rate(suffix, args.fps)
    params = None
    if args.params:
        from unicyclist.params import load

        params = load(args.params)
    result = load_run(src)
    tl = timeline(result, fps=args.fps, speed=args.speed, params=params)
    out.parent.mkdir(parents=True, exist_ok=True)
    from unicyclist.atomic import replacing
    from unicyclist.outlock import output_lock

    # one writer, and the file appears whole (a temporary name renamed into place)
    with output_lock(out), replacing(out) as tmp:
        if suffix == ".html":
            from unicyclist.animation.html import write_html

            write_html(tl, tmp)
        else:
            from unicyclist.animation.video import write_video

            write_video(tl, tmp)
    print(
        json.dumps(
            {
                "run": str(src),
                "out": str(out),
                "frames": tl.frames,
                "fps": tl.fps,
                "speed": tl.speed,
                "duration": tl.duration,
                "status": tl.status,
                "rebuilt": list(tl.rebuilt),
                "bytes": out.stat().st_size,
            },
            indent=1,
        )
    )
    return 0
