"""Usage: python scripts/bench_live.py [--seconds 30] [--window] [--delay 750] [--packet-rate 250]
                                    [--flood 20000]

How well a live trial keeps to real time on this machine: a scripted person in another process
streams master packets (``--packet-rate``, 250 per second by default, up to 1000; over loopback) into run_paced, optionally with the
operator window drawing the delayed view (needs a display, e.g. Xvfb). Prints the achieved rate,
the worst lateness, how many ticks started more than a period late, the median tick's work and,
for scale, this machine's bare mj_step rate on the scene. With ``--flood RATE`` it runs the same
trial twice, quiet and then with a third process flooding the port with RATE bad packets per
second (junk, malformed JSON, spoofed far-ahead seqs), and prints both runs' figures side by side.
The scripted person and the flood run niced (10 and 19): they stand for other machines, so what is
measured is the trial receiving them, not this machine making them on the trial's cores.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import sys
import time

from telescale.tools.cli import Parser, nonneg_float, positive_float


def _person(address, seconds: float, rate: float) -> None:
    """A scripted person: the left hand circles, the right hand lowers."""
    import os
    import socket

    os.nice(10)  # it stands for another machine: its own CPU time must not be the trial's

    from telescale.live import encode

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    t0 = time.perf_counter()
    seq = 0
    period = 1.0 / rate
    while (t := time.perf_counter() - t0) < seconds:
        seq += 1
        arms = {
            "left": {"position": [0.02 * math.sin(t), 0.02 * (1 - math.cos(t)), 0.0]},
            "right": {"position": [0.0, 0.0, -0.03 * min(t / 5, 1.0)]},
        }
        sock.sendto(encode(seq, t, arms), address)
        while time.perf_counter() - t0 < seq * period:  # paced by the clock, not by sleeps
            time.sleep(0.0002)


def _flood(address, seconds: float, rate: float) -> None:
    """Bad packets at ``rate`` per second, in bursts every millisecond."""
    import os
    import socket

    os.nice(19)  # likewise: what is measured is receiving the flood, not making it on this machine

    from telescale.live import encode

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    bad = [
        b"junk" * 10,
        b'{"telescale": 1, "seq": "x"}',
        b"[" * 200,
        encode(2**50, 0.0, {"left": {"position": [0.3, 0.3, 0.3]}}),
        b'{"telescale":1,"seq":1,"arms":{"left":{"position":[1e999,0,0]}}}',
    ]
    t0 = time.perf_counter()
    sent = 0
    while (t := time.perf_counter() - t0) < seconds:
        while sent < rate * t:
            try:
                sock.sendto(bad[sent % len(bad)], address)
            except OSError:
                pass  # the receiver's buffer is full: the kernel drops, as a real flood's would
            sent += 1
        time.sleep(0.0005)


def _run(args, flood: float):
    from telescale import preset
    from telescale.live import NetworkOperator, run_paced
    from telescale.trial import TrialConfig

    observers, view = [], None
    if args.window:
        from telescale.live.view import LiveView

        view = LiveView((800, 450))
        if not view.wait_ready(60):
            view.close()
            print("error: the operator window did not open (no display?)", file=sys.stderr)
            sys.exit(2)
        observers.append(view)
    cfg = TrialConfig(scaling=preset("c=0.2"), delay_s=args.delay / 1000, time_limit=args.seconds)
    op = NetworkOperator(port=0)
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_person, args=(op.address, args.seconds + 1, args.packet_rate))]
    if flood:
        procs.append(ctx.Process(target=_flood, args=(op.address, args.seconds + 1, flood)))
    for p in procs:
        p.start()
    try:
        _, _, stats = run_paced(cfg, op, observers)
    finally:
        for p in procs:
            p.terminate()
        op.close()
        if view is not None:
            view.close()
    return stats, op.counts.to_dict(), (view.skipped if view is not None else None)


def main(argv: list[str] | None = None) -> int:
    """Run and print."""
    p = Parser(prog="bench_live.py", description="Real-time pacing of a live trial.")
    p.add_argument("--seconds", type=positive_float, default=30.0)
    p.add_argument("--delay", type=nonneg_float, default=750.0, metavar="MS")
    p.add_argument("--window", action="store_true", help="draw the operator window too")
    p.add_argument(
        "--packet-rate", type=positive_float, default=250.0, help="packets per second (250)"
    )
    p.add_argument(
        "--flood",
        type=nonneg_float,
        default=0.0,
        metavar="RATE",
        help="also run under a flood of RATE bad packets per second (0: quiet only)",
    )
    args = p.parse_args(argv)
    if not 0 <= args.flood <= 100_000:
        print(f"error: --flood={args.flood:g} is invalid: expected 0 to 100000", file=sys.stderr)
        return 2
    from telescale.tools.bench import record_transfer, time_bare_replay

    runs = [("quiet", 0.0)] + ([(f"flood {args.flood:.0f}/s", args.flood)] if args.flood else [])
    for name, rate in runs:
        stats, counts, skipped = _run(args, rate)
        print(f"{name}: {stats.summary()}")
        print(f"{name}: packets {counts}")
        if skipped is not None:
            print(f"{name}: window {skipped} frames skipped")
    rec = record_transfer()
    bare = len(rec.ctrl) / time_bare_replay(rec)
    print(f"bare mj_step on this machine: {bare:.0f} steps/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
