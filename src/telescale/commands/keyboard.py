"""Usage: python scripts/master_keyboard.py [--host 127.0.0.1] [--port 47815] [--rate 200]

Drive the simulated PSMs from the keyboard: a small window that sends telescale master packets
(version 1, see telescale.live.packets) to a live trial (run_trial.py --operator network --live).

Keys (hold to move the active arm's hand at --speed, 5 cm/s: 1 cm/s of tool at c = 0.2):
  A / D   left / right (x)        W / S   away / toward you (y)        R / F   up / down (z)
  Space   close / open the jaw    Tab     switch arm (left <-> right)
  C       clutch (toggle: the hand moves, the tool holds)               Q / Esc  end the trial
"""

from __future__ import annotations

import sys

from telescale.tools.cli import (
    Parser,
    add_master_arguments,
    check_master_arguments,
    fail,
)

KEYS = {"a": (0, -1), "d": (0, 1), "s": (1, -1), "w": (1, 1), "f": (2, -1), "r": (2, 1)}
TITLE = "telescale keyboard master"


def velocity(held: set[str], speed: float) -> tuple[float, float, float]:
    """The hand velocity [m/s] the held keys ask for."""
    v = [0.0, 0.0, 0.0]
    for key in held:
        if key in KEYS:
            axis, sign = KEYS[key]
            v[axis] += sign * speed
    return v[0], v[1], v[2]


def main(argv: list[str] | None = None) -> int:
    """Open the window and send packets until Q or the window closes."""
    p = Parser(prog="master_keyboard.py", description="Keyboard master for a live trial.")
    add_master_arguments(p)
    args = p.parse_args(argv)
    check_master_arguments(args)
    try:
        import tkinter as tk

        root = tk.Tk()
    except Exception as e:  # noqa: BLE001 - no display or no Tk: the same answer for the user
        fail(f"no window for the keyboard master ({e.__class__.__name__}): run it on a desktop")
    from telescale.live.clients import MasterHands

    hands = MasterHands(args.host, args.port, args.key)
    held: set[str] = set()
    root.title(TITLE)
    label = tk.Label(root, font=("TkFixedFont", 12), justify="left", padx=12, pady=12)
    label.pack()
    keys_help = __doc__.split("Keys", 1)[1].split("\n", 1)[1]
    tk.Label(root, text=keys_help, justify="left", font=("TkFixedFont", 9), padx=12).pack()
    # X repeats a held key as release + press pairs: a release counts once no press follows.
    pending: dict[str, str] = {}

    def on_press(e) -> None:
        key = e.keysym.lower()
        if key in pending:
            root.after_cancel(pending.pop(key))
            return
        if key in KEYS:
            held.add(key)
        elif key == "space":
            hands.toggle_jaw()
        elif key == "tab":
            hands.switch_arm()
        elif key == "c":
            hands.toggle_clutch()
        elif key in ("q", "escape"):
            hands.end()

    def on_release(e) -> None:
        key = e.keysym.lower()
        pending[key] = root.after(40, lambda: (pending.pop(key, None), held.discard(key)))

    root.bind("<KeyPress>", on_press)
    root.bind("<KeyRelease>", on_release)
    period = max(1, round(1000 / args.rate))

    def loop() -> None:
        hands.move(velocity(held, args.speed))
        hands.send()
        label.configure(text=hands.status())
        if hands.ended:
            root.after(200, root.destroy)
            return
        root.after(period, loop)

    root.after(period, loop)
    root.mainloop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
