"""Usage: python scripts/bench_sim.py [--repeats 5]

Steps per second of the full scene (two PSMs, four pegs, two rings) on one core: World.step (grasp
assist, peg welds, divergence check) beside a bare mujoco.mj_step loop, replaying the same recorded
front-ring transfer in the same run. Also the analytic IK's cost per call.
"""

from __future__ import annotations

import os
import statistics
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from telescale.tools.bench import record_transfer, time_bare_replay, time_world_replay  # noqa: E402
from telescale.tools.cli import Parser, positive_int  # noqa: E402
from telescale.world import World  # noqa: E402


def run(repeats: int) -> list[str]:
    """Time both loops with and without sleeping; return the report lines."""
    lines = []
    for sleep in (True, False):
        rec = record_transfer(sleep=sleep)
        steps = len(rec.ctrl)
        bare, world = [], []
        for _ in range(repeats):
            bare.append(steps / time_bare_replay(rec))
            t, w = time_world_replay(rec)
            world.append(steps / t)
        b, s = statistics.median(bare), statistics.median(world)
        lines.append(
            f"sleep={'on ' if sleep else 'off'} {steps} steps ({steps / 1000:.1f} s simulated): "
            f"bare mj_step {b:7.0f} steps/s | World.step {s:7.0f} steps/s | "
            f"World.step slower by {100 * (1 - s / b):4.1f} % (medians of {repeats})"
        )
        lines.append(f"           World events: {[k for _, k, _ in w.events]}")
    w = World()
    q = w.down_quat()
    targets = [np.array([0.03 + 0.01 * np.sin(i), 0.04, 0.03]) for i in range(2000)]
    t0 = time.perf_counter()
    for p in targets:
        w.set_tip_target("left", p, q)
    lines.append(
        f"IK (set_tip_target) {1e6 * (time.perf_counter() - t0) / len(targets):.1f} us/call"
    )
    return lines


def main(argv: list[str] | None = None) -> int:
    """Parse, run, print."""
    p = Parser(description="Benchmark the simulation step.")
    p.add_argument("--repeats", type=positive_int, default=5, help="runs per figure (median)")
    args = p.parse_args(argv)
    for line in run(args.repeats):
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
