"""Usage: python scripts/run_trial.py --mode velocity --delay 750 [--out r.json] [--log r.npz] [--video r.mp4]

Run one full peg-transfer trial with a synthetic operator (or a replayed master recording) and print
its score: completed, time, weighted error (the paper's Table 1) and errors by kind.
"""

from __future__ import annotations

import sys
import time

from telescale.errors import TelescaleError
from telescale.tools.cli import (
    Parser,
    add_trial_arguments,
    add_video_arguments,
    check_outputs,
    fail,
    trial_config_from_args,
)


def build_parser() -> Parser:
    """Command-line flags of this script."""
    p = Parser(prog="run_trial.py", description="Run one peg-transfer trial and print its score.")
    add_trial_arguments(p)
    p.add_argument(
        "--out", default=None, metavar="FILE", help="write the result as JSON (atomically)"
    )
    p.add_argument("--log", default=None, metavar="FILE", help="write the time series as .npz")
    p.add_argument("--quiet", action="store_true", help="no progress; a one-line summary")
    p.add_argument(
        "--video", default=None, metavar="FILE", help="render the trial to an MP4 (30 FPS)"
    )
    add_video_arguments(p)
    return p


def _progress(enabled: bool):
    if not enabled:
        return None
    t0 = time.perf_counter()

    def show(t: float, phase: str, errors: int) -> None:
        wall = time.perf_counter() - t0
        sys.stderr.write(
            f"\r  sim {t:6.1f} s | wall {wall:5.1f} s | {phase:<32.32} | errors {errors:3d} "
        )
        sys.stderr.flush()

    return show


def run(args) -> int:
    """Validate, run, write outputs, print the summary."""
    from telescale.trial import environment, run_trial, save_log_atomic, write_json_atomic

    config = trial_config_from_args(args)
    check_outputs(out=args.out, log=args.log, video=args.video)  # before simulating, not after
    if args.video:
        from telescale.render import ensure_gl

        ensure_gl()
    log = {} if (args.log or args.video) else None
    show = _progress(not args.quiet and sys.stderr.isatty())
    result = run_trial(config, progress=show, log=log)
    if show is not None:
        sys.stderr.write("\n")
    if args.out:
        write_json_atomic(args.out, {**result.to_dict(), "environment": environment()})
    if args.log:
        save_log_atomic(args.log, log, config)
    if args.video:
        from telescale.render import render_video
        from telescale.trial import state_log

        n = render_video(
            state_log(log, config), args.video, args.view, *args.size, antialias=args.antialias
        )
        if not args.quiet:
            print(
                f"video: {args.video} ({n} frames, {args.view} view, {args.size[0]}x{args.size[1]})"
            )
    if args.quiet:
        print(
            f"completed={result.completed} time_s={result.time_s:.2f} weighted_error={result.weighted_error}"
        )
    else:
        print(result.summary())
        if result.reason:
            print(result.reason)
    return 0 if result.status != "diverged" else 1


def main(argv: list[str] | None = None) -> int:
    """Parse flags and run; bad input is a one-line error with exit status 2."""
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except TelescaleError as e:
        fail(str(e))


if __name__ == "__main__":
    sys.exit(main())
