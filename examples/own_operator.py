"""An operator loop of your own over TeleopEnv: a proportional controller that brings each tool
over its ring, seeing only the delayed camera, commanding the master handles through c = 0.2.

    python examples/own_operator.py --delay 750 --seconds 20
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from telescale import TeleopEnv, TrialConfig, ms_to_s, preset
from telescale.operator.base import MasterCommand

SCALE = 0.2


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--delay", type=float, default=750.0, help="round-trip delay in ms (750)")
    p.add_argument("--seconds", type=float, default=20.0, help="simulated seconds (20)")
    p.add_argument("--gain", type=float, default=2.0, help="hand speed per metre of error (2/s)")
    args = p.parse_args(argv)
    cfg = TrialConfig(scaling=preset("c=0.2"), delay_s=ms_to_s(args.delay), time_limit=args.seconds)
    env = TeleopEnv(cfg)
    seen, _ = env.reset(seed=0)
    quat = {a: env.world.down_quat() for a in env.arms}
    hand = {a: np.zeros(3) for a in env.arms}
    env.engage({a: MasterCommand(hand[a], quat[a], 0.3) for a in env.arms})
    centre = {r: pts.mean(axis=0) for r, pts in seen.rings.items()}
    nearest = {
        a: min(centre, key=lambda r: np.linalg.norm(centre[r] - seen.tips[a])) for a in env.arms
    }
    goal = {a: centre[nearest[a]] + [0.0, 0.0, 0.012] for a in env.arms}  # 12 mm above it
    start = {a: float(np.linalg.norm(seen.tips[a] - goal[a])) for a in env.arms}
    done = False
    while not done:
        commands = {}
        for a in env.arms:
            err = goal[a] - seen.tips[a]  # what the delayed frame shows
            step = np.clip(args.gain * err / SCALE * env.dt, -2e-4, 2e-4)
            hand[a] = hand[a] + step
            commands[a] = MasterCommand(hand[a].copy(), quat[a], 0.3)
        seen, _, terminated, truncated, _ = env.step(commands)
        done = terminated or truncated
    out = env.end(None, "the example's time is up")
    for a in env.arms:
        left = float(np.linalg.norm(seen.tips[a] - goal[a]))
        print(
            f"{a}: {1000 * start[a]:.1f} mm from its ring's top at the start, {1000 * left:.1f} mm now"
        )
    print(f"{out.status} after {out.time_s:.1f} s, weighted error {out.weighted_error}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
