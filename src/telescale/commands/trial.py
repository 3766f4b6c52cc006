"""Usage: python scripts/run_trial.py --mode velocity --delay 750 [--out r.json] [--log r.npz] [--video r.mp4]

Run one full peg-transfer trial with a synthetic operator (or a replayed master recording) and print
its score: completed, time, weighted error (the paper's Table 1) and errors by kind.
"""

from __future__ import annotations

import sys
import time

from telescale.errors import TelescaleError
from telescale.interrupt import EXIT_STATUS, interruptible
from telescale.live.network import DEFAULT_PORT
from telescale.tools.cli import (
    Parser,
    add_trial_arguments,
    add_video_arguments,
    check_outputs,
    fail,
    port_arg,
    size_arg,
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
    live = p.add_argument_group("live teleoperation (a person at the controls)")
    live.add_argument(
        "--live", action="store_true", help="pace the simulation to real time (1 kHz of wall time)"
    )
    live.add_argument(
        "--port",
        type=port_arg,
        default=None,
        help=f"UDP port for --operator network ({DEFAULT_PORT})",
    )
    live.add_argument(
        "--bind",
        default=None,
        metavar="ADDR",
        help="address to listen on (127.0.0.1: this machine only; 0.0.0.0: any)",
    )
    live.add_argument(
        "--key-file",
        default=None,
        metavar="FILE",
        help="a shared key: every master packet must be signed with it (HMAC-SHA256); required "
        "with a --bind beyond loopback",
    )
    live.add_argument(
        "--allow",
        default=None,
        metavar="ADDR,ADDR",
        help="addresses besides loopback whose unsigned dVRK streamer JSON is taken",
    )
    live.add_argument(
        "--window", action="store_true", help="show the operator's delayed view in a window"
    )
    live.add_argument(
        "--window-size", type=size_arg, default=(800, 450), metavar="WxH", help="(800x450)"
    )
    live.add_argument(
        "--record-master",
        default=None,
        metavar="FILE",
        help="save the person's master stream as a replay CSV (for --operator replay)",
    )
    return p


def _check_live(args) -> None:
    from telescale.errors import ConfigError

    if args.operator == "network" and not args.live:
        raise ConfigError("--operator network needs --live (a person drives in real time)")
    for flag, value in (
        ("--port", args.port),
        ("--bind", args.bind),
        ("--record-master", args.record_master),
        ("--key-file", args.key_file),
        ("--allow", args.allow),
    ):
        if value is not None and args.operator != "network":
            raise ConfigError(f"{flag} applies to --operator network only")
    if args.operator == "network":
        from telescale.live.network import is_loopback, read_key

        if args.bind is not None and not is_loopback(args.bind) and args.key_file is None:
            raise ConfigError(
                f"--bind {args.bind} listens beyond this machine: give --key-file (a shared key "
                "that signs every packet), or bind 127.0.0.1"
            )
        args.key = read_key(args.key_file) if args.key_file else None  # fails now, read once
    if args.window and not args.live:
        raise ConfigError("--window applies to --live only (render a headless trial with --video)")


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
    _check_live(args)
    check_outputs(
        inputs={"--master": args.master, "--key-file": getattr(args, "key_file", None)},
        out=args.out,
        log=args.log,
        video=args.video,
        record_master=args.record_master,
    )
    if args.video:
        from telescale.render import ensure_gl

        ensure_gl()
    log = {} if (args.log or args.video) else None
    extra = {}
    if args.live:
        result, extra = _run_live(args, config, log)
    else:
        show = _progress(not args.quiet and sys.stderr.isatty())
        result = run_trial(config, progress=show, log=log)
        if show is not None:
            sys.stderr.write("\n")
    if args.out:
        write_json_atomic(args.out, {**result.to_dict(), **extra, "environment": environment()})
    if args.log:
        save_log_atomic(args.log, log, config)
    if result.status == "interrupted":
        wrote = [p for p in (args.out, args.log, getattr(args, "record_master", None)) if p]
        sys.stderr.write(
            f"interrupted: {result.reason} ({result.time_s:.1f} s simulated); "
            f"{'wrote ' + ', '.join(wrote) if wrote else 'nothing to write'}"
            f"{'; no video' if args.video else ''}\n"
        )
        return EXIT_STATUS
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
    if "live" in extra:
        s = extra["live"]
        print(
            f"real time: {s['achieved_hz']:.0f} Hz of {s['target_hz']:.0f} Hz, worst lateness "
            f"{s['worst_lateness_s'] * 1e3:.1f} ms, {s['late_ticks']} ticks more than a period late"
        )
    if "packets" in extra:
        c = extra["packets"]
        dropped = ", ".join(f"{k} {v}" for k, v in c.items() if k != "accepted" and v) or "none"
        print(f"master packets: {c['accepted']} accepted; dropped: {dropped}")
    return 0 if result.status != "diverged" else 1


def _run_live(args, config, log):
    """A real-time trial: a person over UDP (or the synthetic/replay operator, paced)."""
    import time as _time

    from telescale.env import Observer
    from telescale.errors import ConfigError
    from telescale.live import NetworkOperator, run_paced
    from telescale.observers import TimeSeriesLog
    from telescale.trial import result_of

    if args.window:
        from telescale.render import ensure_gl

        ensure_gl()
    observers: list[Observer] = [TimeSeriesLog(log)] if log is not None else []
    view = None
    if args.window:
        import os

        from telescale.live.view import LiveView

        view = LiveView(args.window_size)
        if not view.wait_ready(60.0):
            view.close()
            raise ConfigError(
                f"--window: the operator window did not open (DISPLAY={os.environ.get('DISPLAY')!r}"
                "; a desktop or Xvfb is needed)"
            )
        observers.append(view)
    op = None
    if args.operator == "network":
        from telescale.world import World

        quats = {a: World.down_quat() for a in ("left", "right")}
        key = args.key  # read by _check_live
        allow = tuple(a.strip() for a in (args.allow or "").split(",") if a.strip())
        op = NetworkOperator(
            DEFAULT_PORT if args.port is None else args.port,
            args.bind or "127.0.0.1",
            quats,
            key=key,
            allow=allow,
        )
        host, port = op.address
        print(f"listening for master packets on udp://{host}:{port}", flush=True)
    wall0 = _time.perf_counter()
    try:
        env, outcome, stats = run_paced(config, op, observers)
    finally:
        if view is not None:
            view.close()
        if isinstance(op, NetworkOperator):
            op.close()
    result = result_of(config, outcome, _time.perf_counter() - wall0)
    extra = {"live": stats.to_dict()}
    if view is not None:
        extra["live"]["window_frames_skipped"] = view.skipped
    if isinstance(op, NetworkOperator):
        extra["packets"] = op.counts.to_dict()
        if args.record_master:
            op.save_replay(args.record_master)
            print(
                f"master stream: {args.record_master} (replay it with --operator replay --master)"
            )
    return result, extra


def main(argv: list[str] | None = None) -> int:
    """Parse flags and run; bad input is a one-line error with exit status 2."""
    args = build_parser().parse_args(argv)
    try:
        with interruptible():  # from here a signal ends the trial at the block it reaches
            return run(args)
    except TelescaleError as e:
        fail(str(e))
    except KeyboardInterrupt:  # a second signal while the outputs were written (atomically)
        sys.stderr.write("interrupted again: stopped; no output was left half-written\n")
        return EXIT_STATUS


if __name__ == "__main__":
    sys.exit(main())
