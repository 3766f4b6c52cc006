"""Usage: python scripts/master_spacemouse.py [--host 127.0.0.1] [--port 47815] [--rate 200]

Drive the simulated PSMs with a 3Dconnexion SpaceMouse (pip install -e '.[spacemouse]'): pushing
the cap moves the active arm's hand (full deflection: --speed, 5 cm/s), the left button closes or
opens the jaw, the right button switches arms, both buttons together clutch; Ctrl-C ends the
trial. Sends telescale master packets (version 1) to run_trial.py --operator network --live.
"""

from __future__ import annotations

import sys
import time

from telescale.tools.cli import (
    Parser,
    add_master_arguments,
    check_master_arguments,
    fail,
    positive_float,
)


def main(argv: list[str] | None = None) -> int:
    """Read the SpaceMouse and send packets until Ctrl-C."""
    p = Parser(prog="master_spacemouse.py", description="SpaceMouse master for a live trial.")
    add_master_arguments(p)
    p.add_argument(
        "--deadband", type=positive_float, default=0.08, help="ignored deflection (0.08)"
    )
    args = p.parse_args(argv)
    check_master_arguments(args)
    try:
        import pyspacemouse
    except ImportError:
        fail("master_spacemouse.py needs pyspacemouse: pip install -e '.[spacemouse]'")
    if not pyspacemouse.open():
        fail("no SpaceMouse found (is it plugged in, and may this user read its HID device?)")
    from telescale.live.clients import MasterHands

    hands = MasterHands(args.host, args.port, args.key)
    period = 1.0 / args.rate
    before = (0, 0)
    print(f"sending to udp://{args.host}:{args.port}; Ctrl-C ends the trial", flush=True)
    try:
        while True:
            s = pyspacemouse.read()
            axes = [0.0 if abs(v) < args.deadband else v for v in (s.x, s.y, s.z)]
            buttons = tuple(int(b) for b in (list(s.buttons) + [0, 0])[:2])
            if buttons != before:
                if buttons == (1, 1):
                    hands.toggle_clutch()
                elif buttons == (1, 0) and before == (0, 0):
                    hands.toggle_jaw()
                elif buttons == (0, 1) and before == (0, 0):
                    hands.switch_arm()
                before = buttons
            hands.move(tuple(a * args.speed for a in axes))
            hands.send()
            time.sleep(period)
    except KeyboardInterrupt:
        hands.end()
    return 0


if __name__ == "__main__":
    sys.exit(main())
