"""Usage: python scripts/render_trial.py LOG.npz --video FILE [--view split] [--size 1280x720]

Render a logged trial (run_trial.py --log) to an MP4 at 30 FPS of simulated time: the operator's
delayed endoscope view, the live truth, both stereo eyes, or operator and truth side by side.
"""

from __future__ import annotations

import sys

from telescale.errors import TelescaleError
from telescale.tools.cli import Parser, add_video_arguments, check_outputs, fail


def main(argv: list[str] | None = None) -> int:
    """Parse, render, print what was written."""
    p = Parser(prog="render_trial.py", description="Render a logged trial to video.")
    p.add_argument("log", help="a .npz log written by run_trial.py --log")
    p.add_argument("--video", required=True, metavar="FILE", help="MP4 to write")
    p.add_argument("--first", type=int, default=None, help="first camera frame to render")
    p.add_argument("--last", type=int, default=None, help="last camera frame to render (inclusive)")
    add_video_arguments(p)
    args = p.parse_args(argv)
    try:
        from telescale.render import StateLog, ensure_gl, render_video

        check_outputs(inputs={"log": args.log}, video=args.video)
        ensure_gl()  # before anything imports mujoco; fail before reading or writing anything
        log = StateLog.from_npz(args.log)
        first = 0 if args.first is None else args.first
        last = len(log) - 1 if args.last is None else args.last
        if not (0 <= first <= last < len(log)):
            fail(
                f"--first {first} / --last {last} are invalid: expected 0 <= first <= last <= {len(log) - 1}"
            )
        n = render_video(
            log,
            args.video,
            args.view,
            *args.size,
            antialias=args.antialias,
            frames=range(first, last + 1),
        )
    except TelescaleError as e:
        fail(str(e))
    print(
        f"{args.video}: {n} frames ({n / 30:.1f} s), {args.view} view, {args.size[0]}x{args.size[1]}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
