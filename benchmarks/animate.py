"""Time and size of rendering a 20 s run as an interactive page and as an mp4.

Run:  python benchmarks/animate.py [--fps N]
The run: ``ride-turn`` (both LQG controllers, heading step, then speed step) on the full
nonlinear model of the thesis robot, 20 s. It is simulated once (not timed), written as a
``simulate --out`` folder would be, then, each timed from reading the folder to the
written file, the same steps as ``unicyclist animate``:

- html_s, html_mib: the self-contained page at 25 frames/s (plotly.js inside);
- mp4_s, mp4_mib: the 1280x720 H.264 video at 25 frames/s, real time.

Targets: each within 60 s, the page within 10 MiB. Ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from unicyclist.animation.html import write_html
from unicyclist.animation.timeline import load_run, timeline
from unicyclist.animation.video import write_video
from unicyclist.design.spec import thesis_spec
from unicyclist.params import preset
from unicyclist.sim import scenarios


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fps", type=float, default=25.0)
    ap.add_argument("--duration", type=float, default=20.0)
    args = ap.parse_args()
    params, spec = preset("thesis"), thesis_spec()
    result = scenarios.run("ride-turn", params, spec, plant="full", duration=args.duration)
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        run.mkdir()
        result.to_netcdf(run / "data.nc")
        out = {}
        for kind in ("html", "mp4"):
            path = Path(tmp) / f"ride.{kind}"
            t0 = time.perf_counter()
            tl = timeline(load_run(run), fps=args.fps)
            if kind == "html":
                write_html(tl, path)
            else:
                write_video(tl, path)
            out[f"{kind}_s"] = round(time.perf_counter() - t0, 2)
            out[f"{kind}_mib"] = round(path.stat().st_size / 2**20, 3)
            print(f"{kind}: {tl.frames} frames, {out[f'{kind}_s']} s, {out[f'{kind}_mib']} MiB")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
