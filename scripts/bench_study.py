"""Usage: python scripts/bench_study.py [--participants 2] [--workers 2] [--seed 0]

Where a study's time goes, measured two ways:

1. **Components of one trial.** One c = 0.2 trial at 750 ms (the typical participant, seed 0) runs
   under cProfile; the loop's top-level calls are disjoint, so their cumulative times split the
   trial: physics (mj_step), the rest of World.step (grasp assist, peg welds, health check), IK,
   the operator, the teleoperation chain, the safety filter (the last four once per block of
   ticks), observation and scoring, percepts.
   The profiler slows Python code more than MuJoCo's C, so shares are indicative; the unprofiled
   wall time of the same trial is printed beside them.
2. **Throughput.** A small study (``--participants`` people, both delays, the whole protocol) runs
   on ``--workers`` processes, and the script prints trials per minute, the workers' mean
   real-time factor, and the wall time a 17-participant study would need at that rate.
"""

from __future__ import annotations

import cProfile
import os
import pstats
import sys
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from telescale.tools.cli import Parser, nonneg_int, positive_int  # noqa: E402

# (label, file suffix, function name) of the trial loop's top-level calls.
PARTS = (
    ("physics: mj_step", "", "<built-in method mujoco._functions.mj_step>"),
    ("world: grasp assist, welds, health", "world/__init__.py", "step"),
    ("IK (joint_targets)", "world/__init__.py", "joint_targets"),
    ("operator (act_block)", "synthetic.py", "act_block"),
    ("teleop chain (step_block)", "teleop.py", "step_block"),
    ("safety filter (step_block)", "safety.py", "step_block"),
    ("observe + score", "sensing.py", "observe"),
    ("observe + score", "scoring.py", "update"),
    ("camera percepts", "env.py", "percept"),
)


def profile_trial(seed: int) -> None:
    """Print the component split of one trial."""
    from telescale.study import scaling_for
    from telescale.trial import TrialConfig, run_trial

    cfg = TrialConfig(scaling=scaling_for("c=0.2"), delay_s=0.75, seed=seed)
    t0 = time.perf_counter()
    plain = run_trial(cfg)
    wall = time.perf_counter() - t0
    prof = cProfile.Profile()
    prof.enable()
    run_trial(cfg)
    prof.disable()
    stats = pstats.Stats(prof).stats
    total = sum(v[2] for v in stats.values())  # total tottime = profiled run time
    got: dict[str, float] = {}
    for (fname, _line, func), (_cc, _nc, _tt, ct, _callers) in stats.items():
        for label, suffix, name in PARTS:
            if suffix == "" and func == name or suffix and fname.endswith(suffix) and func == name:
                got[label] = got.get(label, 0.0) + ct
    world_step = got.get("world: grasp assist, welds, health", 0.0)
    got["world: grasp assist, welds, health"] = world_step - got.get("physics: mj_step", 0.0)
    got["other (trial loop, logging)"] = total - sum(got.values())
    print(
        f"one trial: c=0.2, 750 ms, typical participant, seed {seed}: {plain.sim_seconds:.1f} s "
        f"simulated in {wall:.1f} s wall ({plain.sim_seconds / wall:.1f}x real time, unprofiled)"
    )
    print(f"{'component':38s} {'share':>6s}")
    for label, v in sorted(got.items(), key=lambda kv: -kv[1]):
        print(f"{label:38s} {v / total:6.1%}")


def throughput(participants: int, workers: int, seed: int) -> None:
    """Run a small study and print trials/min and the 17-participant extrapolation."""
    from telescale.study import StudyConfig, run_study

    cfg = StudyConfig(participants=participants, delays_ms=(0.0, 750.0), seed=seed)
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        recs = run_study(cfg, out, workers=workers)
        wall = time.perf_counter() - t0
    busy = sum(r["wall_seconds"] for r in recs)
    sim = sum(r["time_s"] for r in recs)
    per_min = len(recs) / (wall / 60)
    full = 17 * len(recs) / participants
    print(
        f"study: {participants} participants x 2 delays = {len(recs)} trials on {workers} workers "
        f"in {wall / 60:.1f} min: {per_min:.1f} trials/min, {sim / busy:.1f}x real time per worker"
    )
    print(f"a 17-participant study ({full:.0f} trials) at this rate: {full / per_min:.0f} min")


def main(argv: list[str] | None = None) -> int:
    """Parse and run both measurements."""
    p = Parser(prog="bench_study.py", description="Where a study's time goes.")
    p.add_argument("--participants", type=positive_int, default=2)
    p.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1)
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--skip-study", action="store_true", help="only the one-trial profile")
    args = p.parse_args(argv)
    profile_trial(args.seed)
    if not args.skip_study:
        throughput(args.participants, args.workers, args.seed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
