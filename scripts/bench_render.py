"""Usage: python scripts/bench_render.py [--repeats 3] [--antialias]

Frames per second of offscreen rendering on this CPU machine, per view, at 640x480 and 1280x720,
from a short logged trial (rendering with the overlay; and rendering plus H.264 encoding).
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time

from telescale.tools.cli import Parser, positive_int


def run(repeats: int, antialias: bool) -> list[str]:
    """Time every view and size; return the report lines."""
    from telescale.render import VIEWS, TrialRenderer, VideoWriter, ensure_gl
    from telescale.scaling import Scaling
    from telescale.trial import TrialConfig, run_trial, state_log

    backend = ensure_gl()
    cfg = TrialConfig(scaling=Scaling.from_params("velocity"), delay_s=0.75, time_limit=4.0)
    raw = {}
    run_trial(cfg, log=raw)
    log = state_log(raw, cfg)
    frames = range(len(log))
    lines = [
        f"backend {backend}, antialias {'4x' if antialias else 'off'}, {len(log)} frames per run, "
        f"medians of {repeats}"
    ]
    for w, h in ((640, 480), (1280, 720)):
        for view in VIEWS:
            render_fps, video_fps = [], []
            with TrialRenderer(log, view, w, h, antialias=antialias) as r:
                r.frame(0)
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    for k in frames:
                        r.frame(k)
                    render_fps.append(len(frames) / (time.perf_counter() - t0))
                with tempfile.TemporaryDirectory() as d:
                    writer = VideoWriter(os.path.join(d, "b.mp4"), w, h)
                    t0 = time.perf_counter()
                    for k in frames:
                        writer.write(r.frame(k))
                    writer.close()
                    video_fps.append(len(frames) / (time.perf_counter() - t0))
            lines.append(
                f"{w}x{h} {view:<9} render {statistics.median(render_fps):6.1f} fps | "
                f"render + {writer.codec} {statistics.median(video_fps):6.1f} fps"
            )
    return lines


def main(argv: list[str] | None = None) -> int:
    """Parse, run, print."""
    p = Parser(description="Benchmark offscreen rendering.")
    p.add_argument("--repeats", type=positive_int, default=3)
    p.add_argument("--antialias", action="store_true")
    args = p.parse_args(argv)
    for line in run(args.repeats, args.antialias):
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
