"""The task plan: each transfer's grasp, lift, hand-off and placement, re-planned from what is seen (a ring that slipped is picked up again)."""

from __future__ import annotations

import math
from collections.abc import Generator

import numpy as np

from telescale import board as B
from telescale.operator.hand import (
    APPROACH,
    CLEAR_Z,
    HANDOFF_CENTRE,
    JAW_CLOSED,
    JAW_FULL,
    JAW_OPEN,
    JAW_RELEASE,
    JAW_WIDE,
    LIFT_Z,
    TOL_COARSE,
    TOL_FINE,
    TOL_PLACE,
)
from telescale.task import GRASP_TILT, grasp_point, grasp_pose, transfers


class TaskScript:
    """Mixin of :class:`~telescale.operator.synthetic.SyntheticOperator`: the reactive task plan."""

    def _jaw(self, arm: str, value: float, duration: float = 0.25) -> Generator[float, None, None]:
        yield self._schedule(arm, np.zeros(3), duration, jaw=value)

    def _script(self) -> Generator[float, None, None]:
        yield self.t + self.p.tau_h
        for tr in transfers(self.direction):
            ok = yield from self._transfer(tr)
            if not ok:
                self._gave_up = True
                break
        self._phase = "retreat"
        if self._gave_up:
            for arm in self.arms:
                yield from self._let_go(arm)
        for arm in self.arms:
            yield from self._go(arm, self._home(arm), TOL_COARSE * 3, jaw=0.3, max_moves=4)
        self._phase = "done"
        self._done = True

    def _let_go(self, arm: str) -> Generator[float, None, None]:
        """Open the jaw on any ring the view shows this arm holding, and wait to see it free,
        before the arm withdraws: a plan given up mid hand-off has the ring in both jaws, and
        drawing both back with it held pulls it apart."""
        held = [r for r, hands in self.seen.holders.items() if arm in hands]
        if not held:
            return
        yield from self._jaw(arm, JAW_WIDE)
        yield from self._see(
            lambda s: all(arm not in s.holders[r] for r in held), self.delay + self.p.tau_h + 0.4
        )

    def _home(self, arm: str) -> np.ndarray:
        return np.array(B.HOME[arm])

    def _transfer(self, tr) -> Generator[float, None, bool]:
        ring = tr.ring
        for _ in range(12):
            seen = self.seen
            if tr.target in seen.pegs_down:
                return False
            holders = seen.holders[ring]
            if not holders and seen.threaded[ring] == tr.target:
                return True
            if not holders:
                if seen.threaded[ring] is None and self.p.caution > 0:
                    self._take_care(seen_error=True)  # a ring to pick up from where it fell
                centre = seen.rings[ring].mean(axis=0)
                arm = (
                    tr.giver
                    if (centre[0] - 0.05) * (1 if tr.giver == "left" else -1) < 0
                    else tr.taker
                )
                self._phase = f"pick {ring} ({arm})"
                yield from self._pick(arm, ring)
            elif holders == frozenset({tr.giver}):
                self._phase = f"hand-off {ring}"
                yield from self._handoff(tr.giver, tr.taker, ring)
            elif holders == frozenset({tr.giver, tr.taker}):
                self._phase = f"release {ring} ({tr.giver})"
                yield from self._release_and_park(tr.giver, ring, JAW_WIDE)
            elif holders == frozenset({tr.taker}):
                self._phase = f"place {ring} on {tr.target}"
                yield from self._place(tr.taker, ring, tr.target)
            yield self.t + self.p.tau_h
        return False

    def _over(
        self, arm: str, target: np.ndarray, quat=None, jaw=None
    ) -> Generator[float, None, None]:
        """Reach a point above target from above the pegs: rise first if low, then across."""
        tip = self._predicted_tip(arm)
        far = float(np.linalg.norm((target - tip)[:2])) > 0.004
        if far and tip[2] < CLEAR_Z - 0.002:
            yield from self._go(
                arm,
                np.array([tip[0], tip[1], CLEAR_Z]),
                TOL_COARSE * 2,
                quat=quat,
                jaw=jaw,
                max_moves=2,
            )
            quat = jaw = None
        if far:
            high = np.array([target[0], target[1], max(CLEAR_Z, target[2])])
            yield from self._go(arm, high, TOL_COARSE * 1.5, quat=quat, jaw=jaw, max_moves=4)
            quat = jaw = None
        yield from self._go(arm, target, TOL_COARSE, quat=quat, jaw=jaw)

    def _grasp(self, arm: str, ring: str, back_off: float) -> Generator[float, None, bool]:
        """Hover over the ring's grasp point, descend, close, and check (by eye) that it holds;
        on a miss, open and back off upward by ``back_off``."""
        point, radial = grasp_point(self.seen.rings[ring], arm)
        tip, quat = grasp_pose(point, radial, GRASP_TILT)
        jaw_open = min(JAW_OPEN + self.p.jaw_margin, JAW_FULL)
        yield from self._over(arm, tip + [0, 0, APPROACH], quat=quat, jaw=jaw_open)
        point, radial = grasp_point(self.seen.rings[ring], arm)  # look again from close by
        tip, _ = grasp_pose(point, radial, GRASP_TILT)
        if self._hasty():  # close with the final approach, on the view of before it
            yield from self._go(arm, tip, TOL_FINE, jaw=JAW_CLOSED, max_moves=1)
            yield from self._ensure_jaw(arm, JAW_CLOSED)
        else:
            yield from self._go(arm, tip, TOL_FINE)
            yield from self._jaw(arm, JAW_CLOSED)
        held = yield from self._see(lambda s: arm in s.holders[ring], self.delay + 0.4)
        if not held:
            yield from self._jaw(arm, jaw_open)
            up = self._predicted_tip(arm) + [0, 0, back_off]
            yield from self._go(arm, up, TOL_COARSE, max_moves=2)
        return held

    def _pick(self, arm: str, ring: str) -> Generator[float, None, bool]:
        held = yield from self._grasp(arm, ring, back_off=0.008)
        if not held:
            return False
        yield self.t + self.p.tau_h
        up = self._predicted_tip(arm).copy()
        up[2] = LIFT_Z
        yield from self._go(arm, up, TOL_COARSE * 1.5, max_moves=4)
        return True

    def _ensure_jaw(self, arm: str, value: float) -> Generator[float, None, None]:
        """The jaw action, if the approach it went with did not need a move (already there)."""
        h = self.hands[arm]
        if (h.move.jaw1 if h.move is not None else h.jaw) != value:
            yield from self._jaw(arm, value)

    def _handoff(self, giver: str, taker: str, ring: str) -> Generator[float, None, None]:
        offset = self.seen.rings[ring].mean(axis=0) - self.seen.tips[giver]
        if self.p.bimanual > 0 and self.rng.random() < self.p.bimanual:
            self._start_towards(taker, HANDOFF_CENTRE + [0.0, 0.0, APPROACH + 0.004])
        yield from self._go(giver, HANDOFF_CENTRE, TOL_COARSE, offset=offset, max_moves=6)
        yield self.t + self.wait  # let the ring settle in view
        if giver in self.seen.holders[ring]:
            yield from self._grasp(taker, ring, back_off=0.01)

    def _start_towards(self, arm: str, goal: np.ndarray) -> None:
        """Send one ballistic move of ``arm`` toward goal and go on without waiting for it (the
        other hand is busy): both arms move at once."""
        tip = self._predicted_tip(arm)
        err = np.asarray(goal, dtype=float) - tip
        dslave = float(np.linalg.norm(err))
        if dslave < 4 * TOL_COARSE:
            return
        ds = err * self.p.f
        unit = ds / float(np.linalg.norm(ds))
        duration, dhand = self._plan(float(np.linalg.norm(ds)), self.v_peak, TOL_COARSE, tip, unit)
        # Not while the other hand works would it clutch: the move stops short of the edge of
        # the hand's workspace (0.9 r_ws), and is dropped if that leaves less than a fifth.
        pos, limit = self.hands[arm].pos, 0.9 * self.p.r_ws
        b, c = float(pos @ unit), float(pos @ pos) - limit * limit
        reach = -b + math.sqrt(max(b * b - c, 0.0))  # hand distance along unit to the edge
        if reach < 0.2 * dhand:
            return
        if reach < dhand:
            ds = ds * (reach / dhand)
            duration, dhand = self._plan(
                float(np.linalg.norm(ds)), self.v_peak, TOL_COARSE, tip, unit
            )
        self._send(arm, unit, dhand, duration, ds)

    def _release_and_park(self, arm: str, ring: str, jaw: float) -> Generator[float, None, None]:
        back = self._predicted_tip(arm) + [0.0, -0.008, 0.012]
        if self._hasty():  # open and back away at once, before the view shows the ring free
            yield from self._go(arm, back, TOL_COARSE * 2, jaw=jaw, max_moves=2)
            yield from self._ensure_jaw(arm, jaw)
        else:
            yield from self._jaw(arm, jaw)
            yield from self._see(lambda s: arm not in s.holders[ring], self.delay + 0.4)
            back = self._predicted_tip(arm) + [0.0, -0.008, 0.012]
            yield from self._go(arm, back, TOL_COARSE * 2, max_moves=2)
        yield from self._go(arm, self._home(arm), TOL_COARSE * 3, max_moves=3)

    def _place(self, arm: str, ring: str, peg: str) -> Generator[float, None, None]:
        px, py = B.PEG_XY[peg]

        def offset() -> np.ndarray:
            return self.seen.rings[ring].mean(axis=0) - self.seen.tips[arm]

        above = np.array([px, py, B.PEG_HEIGHT + 0.009])
        yield from self._go(arm, above + [0, 0, 0.006], TOL_COARSE, offset=offset(), max_moves=5)
        down = np.array([px, py, B.PEG_HEIGHT - 0.007])
        if self._hasty():  # release on the way down from the coarse alignment, on a stale view
            yield from self._go(
                arm, down, TOL_COARSE, offset=offset(), jaw=JAW_RELEASE, max_moves=1
            )
            yield from self._ensure_jaw(arm, JAW_RELEASE)
        else:
            yield from self._go(arm, above, TOL_PLACE, offset=offset(), max_moves=8)
            yield from self._go(arm, down, TOL_COARSE, offset=offset(), max_moves=4)
            yield from self._jaw(arm, JAW_RELEASE)
        yield from self._see(lambda s: arm not in s.holders[ring], self.delay + 0.4)
        tip = self._predicted_tip(arm)
        away = tip[:2] - np.array([px, py])
        away = 0.002 * away / max(float(np.linalg.norm(away)), 1e-9)
        yield from self._go(arm, tip + [away[0], away[1], 0.0], TOL_COARSE, max_moves=1)
        yield from self._go(arm, tip + [away[0], away[1], 0.02], TOL_COARSE * 2, max_moves=2)
        yield self.t + self.wait
