"""Usage: python scripts/bench_scaling.py [--repeats 5] [--samples 1000000]

Cost of the master-to-slave chain: per-sample stepping cost per arm [us] for each mode (1 kHz, 750 ms
delay), and the offline mapping's throughput on a long trajectory. Prints medians of several runs.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from telescale.board import peg_tops
from telescale.scaling import Scaling
from telescale.teleop import MODES, ArmTeleop, map_master_trajectory
from telescale.tools.cli import Parser, positive_int


def build_parser() -> Parser:
    """Command-line flags of this script."""
    p = Parser(description="Benchmark the scaling chain.")
    p.add_argument("--repeats", type=positive_int, default=5, help="runs per figure (median)")
    p.add_argument("--samples", type=positive_int, default=1_000_000, help="offline samples")
    p.add_argument("--step-samples", type=positive_int, default=100_000, help="stepping samples")
    return p


def master_walk(n: int, seed: int = 0) -> np.ndarray:
    """A smooth random hand path (N, 3) [m] moving at a few cm/s."""
    rng = np.random.default_rng(seed)
    v = np.cumsum(rng.normal(0, 2e-4, (n, 3)), axis=0)
    v -= np.linspace(0, 1, n)[:, None] * v[-1]
    return 0.05 + np.cumsum(v, axis=0) * 1e-3


def run(args) -> list[str]:
    """Time every mode; return the printed lines."""
    lines = []
    tops = peg_tops()
    m = master_walk(args.step_samples)
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    for mode in MODES:
        extra = {"peg_tops": tuple(map(tuple, tops))} if mode == "positional" else {}
        cfg = Scaling.from_params(mode, **extra)
        times = []
        for _ in range(args.repeats):
            arm = ArmTeleop(cfg, delay_s=0.75, rate_hz=1000.0, initial_slave=m[0])
            step = arm.step
            t0 = time.perf_counter()
            for x in m:
                step(x, quat, 0.3)
            times.append((time.perf_counter() - t0) / len(m) * 1e6)
        lines.append(
            f"step  {mode:<10} median {statistics.median(times):6.2f} us/sample/arm "
            f"(min {min(times):.2f}, max {max(times):.2f}, {args.repeats} runs)"
        )
    big = master_walk(args.samples, seed=1)
    for mode in MODES:
        rates = []
        for _ in range(max(1, args.repeats // 2)):
            t0 = time.perf_counter()
            map_master_trajectory(
                big,
                mode=mode,
                delay_s=0.75,
                rate_hz=1000.0,
                initial_slave=big[0],
                **({"peg_tops": tops} if mode == "positional" else {}),
            )
            rates.append(len(big) / (time.perf_counter() - t0))
        lines.append(
            f"map   {mode:<10} median {statistics.median(rates) / 1e3:7.1f} k samples/s "
            f"on {len(big):,} samples"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    """Parse, run, print."""
    for line in run(build_parser().parse_args(argv)):
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
