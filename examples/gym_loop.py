"""A few steps of a learning loop on telescale/ScalingPolicy-v0 (a random policy as a stand-in
for a learner). gymnasium.make finds the environment after pip install, with no import of
telescale.

    python examples/gym_loop.py --steps 50 --delay 750
"""

from __future__ import annotations

import argparse
import sys

import gymnasium as gym
import numpy as np

try:  # an editable checkout has no telescale-gym.pth; a wheel install does not need this
    import _telescale_gym

    _telescale_gym.install()
except ImportError:
    pass


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=50, help="agent steps of 0.1 s (50)")
    p.add_argument("--delay", type=float, default=750.0, help="round-trip delay in ms (750)")
    p.add_argument("--policy", default=None, help="a plug-in policy whose parameters to set")
    args = p.parse_args(argv)
    kw = {} if args.policy is None else {"policy": args.policy}
    env = gym.make("telescale/ScalingPolicy-v0", delay_ms=args.delay, **kw)
    obs, info = env.reset(seed=0)
    total = 0.0
    for _ in range(args.steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        total += reward
        if terminated or truncated:
            break
    print(
        f"{info['tick']} ticks ({info['time']:.1f} s), return {total:.2f}, "
        f"weighted error {info['weighted_error']}, observation {np.round(obs[:3], 4)}"
    )
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
