"""Live trials: the environment paced to real time, one control tick per period.

Tick ``n`` is due at ``t0 + n / rate`` on the wall clock. The loop sleeps until a tick is due,
asks the operator (a person at a :class:`~telescale.live.network.NetworkOperator`) for that tick's
commands and steps the environment (sleeping while a tick is more than :data:`SPIN_S` away,
spinning after). A tick that starts late is not skipped (simulated time never
drops a tick): the loop runs the next ticks without sleeping until it has caught up, and counts
every tick that started more than one period late. :class:`PacingStats` reports the achieved
rate and the worst lateness, so a run that could not keep up says so.
"""

from __future__ import annotations

import gc
import time
from dataclasses import asdict, dataclass

from telescale import interrupt
from telescale.env import Observer, TeleopEnv
from telescale.operator.base import Operator
from telescale.operator.registry import make_operator

__all__ = ["SPIN_S", "PacingStats", "run_paced"]

# The loop sleeps until this long before a tick is due, then spins. A tick's work right after a
# sleep took 2.4x as long as on a busy core (446 vs 184 us median on the 2-core machine), so live
# mode keeps its core busy: the operator window has the other one.
SPIN_S = 0.002


@dataclass
class PacingStats:
    """How well a live run kept to real time.

    Attributes:
        ticks: control ticks run.
        sim_seconds: simulated time [s].
        wall_seconds: wall time from the first tick's due time to the end [s].
        achieved_hz: ticks per wall second.
        target_hz: the control rate.
        worst_lateness_s: the latest any tick started after it was due [s].
        late_ticks: ticks that started more than one period late (fell behind).
        median_step_s: the median wall time of one tick's work (operator + step) [s].
    """

    ticks: int
    sim_seconds: float
    wall_seconds: float
    achieved_hz: float
    target_hz: float
    worst_lateness_s: float
    late_ticks: int
    median_step_s: float

    def to_dict(self) -> dict:
        """A JSON-ready dict."""
        return asdict(self)

    def summary(self) -> str:
        """One line."""
        return (
            f"real time: {self.achieved_hz:.0f} Hz of {self.target_hz:.0f} Hz over "
            f"{self.wall_seconds:.1f} s, worst lateness {self.worst_lateness_s * 1e3:.1f} ms, "
            f"{self.late_ticks} ticks more than a period late, median tick "
            f"{self.median_step_s * 1e6:.0f} us"
        )


def run_paced(config, op: Operator | None = None, observers: list[Observer] | None = None):
    """Run a trial of ``config`` with ``op`` (None: the operator the config names, built for the
    environment) in real time until the task ends, the operator is done or the time limit;
    return ``(env, outcome, stats)``. Automatic garbage collection is off
    during the run and a young-generation collection runs at every camera frame instead (a full
    collection inside a tick would make it late)."""
    env = TeleopEnv(config, [*(observers or []), _CollectAtFrames()])
    seen, _ = env.reset(seed=config.seed)
    if op is None:
        op = make_operator(config, env)
    env.engage(op.reset(seen))
    dt = env.dt
    gc_was = gc.isenabled()
    gc.disable()
    status, reason = None, ""
    worst, late, work = 0.0, 0, []
    t0 = time.perf_counter()
    try:
        while True:
            n = env.n + 1
            due = t0 + n * dt
            now = time.perf_counter()
            if now < due - SPIN_S:
                time.sleep(due - now - SPIN_S)
            while now < due:  # spin the last stretch: a core woken from sleep runs slowly
                now = time.perf_counter()
            lateness = now - due
            if lateness > worst:
                worst = lateness
            if lateness > dt:
                late += 1
            commands = op.act(n * dt, seen)
            seen, _, terminated, truncated, _ = env.step(commands)
            work.append(time.perf_counter() - now)
            if terminated:
                break
            if op.done():
                status, reason = "incomplete", "the operator ended the trial"
                break
            if (signal_name := interrupt.requested()) is not None:
                status, reason = "interrupted", f"stopped by {signal_name} at the tick reached"
                break
            if truncated:
                break
    finally:
        if gc_was:
            gc.enable()
    wall = time.perf_counter() - t0
    outcome = env.end(status, reason)
    work.sort()
    stats = PacingStats(
        ticks=env.n,
        sim_seconds=env.n * dt,
        wall_seconds=wall,
        achieved_hz=env.n / wall if wall > 0 else 0.0,
        target_hz=1.0 / dt,
        worst_lateness_s=max(worst, 0.0),
        late_ticks=late,
        median_step_s=work[len(work) // 2] if work else 0.0,
    )
    return env, outcome, stats


class _CollectAtFrames(Observer):
    """A young-generation collection at each camera frame, while automatic collection is off."""

    def on_frame(self, env: TeleopEnv) -> None:
        gc.collect(0)
