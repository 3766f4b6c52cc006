"""Usage: python scripts/bench_live.py [--seconds 30] [--window] [--delay 750] [--packet-rate 250]

How well a live trial keeps to real time on this machine: a scripted person in another process
streams master packets (``--packet-rate``, 250 per second by default, up to 1000; over loopback) into run_paced, optionally with the
operator window drawing the delayed view (needs a display, e.g. Xvfb). Prints the achieved rate,
the worst lateness, how many ticks started more than a period late, the median tick's work and,
for scale, this machine's bare mj_step rate on the scene.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import sys
import time

from telescale.tools.cli import Parser, nonneg_float, positive_float


def _person(address, seconds: float, rate: float) -> None:
    """A scripted person: the left hand circles, the right hand lowers."""
    import socket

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


def main(argv: list[str] | None = None) -> int:
    """Run and print."""
    p = Parser(prog="bench_live.py", description="Real-time pacing of a live trial.")
    p.add_argument("--seconds", type=positive_float, default=30.0)
    p.add_argument("--delay", type=nonneg_float, default=750.0, metavar="MS")
    p.add_argument("--window", action="store_true", help="draw the operator window too")
    p.add_argument(
        "--packet-rate", type=positive_float, default=250.0, help="packets per second (250)"
    )
    args = p.parse_args(argv)
    from telescale import preset
    from telescale.live import NetworkOperator, run_paced
    from telescale.tools.bench import record_transfer, time_bare_replay
    from telescale.trial import TrialConfig

    observers = []
    view = None
    if args.window:
        from telescale.live.view import LiveView

        view = LiveView((800, 450))
        if not view.wait_ready(60):
            print("error: the operator window did not open (no display?)", file=sys.stderr)
            return 2
        observers.append(view)
    cfg = TrialConfig(scaling=preset("c=0.2"), delay_s=args.delay / 1000, time_limit=args.seconds)
    op = NetworkOperator(port=0)
    person = mp.get_context("spawn").Process(
        target=_person, args=(op.address, args.seconds + 1, args.packet_rate)
    )
    person.start()
    try:
        _, _, stats = run_paced(cfg, op, observers)
    finally:
        person.terminate()
        op.close()
        if view is not None:
            view.close()
    rec = record_transfer()
    bare = len(rec.ctrl) / time_bare_replay(rec)
    print(stats.summary())
    print(f"packets: {op.counts.to_dict()}")
    if view is not None:
        print(f"window: {view.skipped} frames skipped")
    print(f"bare mj_step on this machine: {bare:.0f} steps/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
