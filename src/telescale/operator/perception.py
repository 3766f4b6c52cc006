"""What the operator sees: the delayed view with depth-weighted perception noise, pushed pegs and the recoil from them, and the tool's position predicted from what is in flight."""

from __future__ import annotations

import numpy as np

from telescale import board as B
from telescale.operator.base import Percept
from telescale.operator.hand import TOL_COARSE
from telescale.operator.motion import (
    min_jerk,
)

# The recoil (Participant.recoil): a peg is seen pushed once its top is this far from rest (half
# the 2 mm that scores as moving it: a bend of about 3 degrees, several times anyone's perception
# noise), by the arm whose seen tip is nearest its axis within PUSH_NEAR; that arm draws its tool
# back this far from the axis, across and up.
PUSH_SEEN = 1.0e-3  # [m]
PUSH_NEAR = 0.012  # [m]
RECOIL_AWAY, RECOIL_UP = 0.003, 0.003  # [m]
# Camera view direction (board frame) of the endoscope, for depth-weighted perception noise.
_VIEW = np.array(B.ENDOSCOPE_VIEW)
_VIEW = _VIEW / np.linalg.norm(_VIEW)


class Perception:
    """Mixin of :class:`~telescale.operator.synthetic.SyntheticOperator`: seeing the delayed view."""

    def _noise(self) -> np.ndarray:
        lat = self.rng.normal(0.0, self.p.sigma_lateral, 3)
        lat -= (lat @ _VIEW) * _VIEW
        return lat + _VIEW * self.rng.normal(0.0, self.p.sigma_depth)

    def _perceive(self, pc: Percept) -> Percept:
        if self.ghosts is not None:  # the ghost is seen anew with each frame on the screen
            self._ghost_noise = {a: self._noise() for a in self.arms}
        return Percept(
            time=pc.time,
            tips={a: p + self._noise() for a, p in pc.tips.items()},
            jaws=dict(pc.jaws),
            rings={r: pts + self._noise() for r, pts in pc.rings.items()},
            holders=dict(pc.holders),
            threaded=dict(pc.threaded),
            pegs_down=pc.pegs_down,
            touched=pc.touched,
            pegs_moved=pc.pegs_moved,
        )

    def _notice_pushes(self, last: Percept) -> None:
        """``recoil``: a peg this frame first shows bent (its top ``PUSH_SEEN`` from rest) is
        seen pushed by the arm whose seen tip is nearest its axis, within ``PUSH_NEAR``; with
        probability ``recoil`` that arm stops one reaction time on (not again until it has seen
        its last stop through)."""
        for peg, moved in self.seen.pegs_moved.items():
            if moved <= PUSH_SEEN or last.pegs_moved.get(peg, 0.0) > PUSH_SEEN:
                continue
            if peg in self.seen.pegs_down:
                continue
            axis = np.asarray(B.PEG_XY[peg])
            near = {a: float(np.linalg.norm(self.seen.tips[a][:2] - axis)) for a in self.arms}
            arm = min(near, key=near.__getitem__)
            if near[arm] > PUSH_NEAR or arm in self._recoil_due or self.t < self._quiet[arm]:
                continue
            if self.p.recoil < 1 and self.rng.random() >= self.p.recoil:
                continue
            self._recoil_due[arm] = (self.t + self.p.tau_h, peg)

    def _recoil(self, arm: str, peg: str) -> None:
        """Stop ``arm``'s hand where it is and draw its tool back from ``peg``, across and up,
        at the homing speed (a jaw action under way goes on); the plan waits to see it."""
        h = self.hands[arm]
        if self._done or (h.move is not None and h.move.clutch):
            return  # a clutching hand does not move the tool
        jaw = None
        if h.move is not None:  # what the stopped move will not do is no longer in flight
            jaw = h.move.jaw1
            s = h.move.at(self.t)[2]
            self.sent[arm] = [
                (t0, self.t - t0, ds * s) if t0 == h.move.t0 else (t0, dur, ds)
                for t0, dur, ds in self.sent[arm]
            ]
        tip = self._predicted_tip(arm)
        away = tip[:2] - np.asarray(B.PEG_XY[peg])
        away = away / max(float(np.linalg.norm(away)), 1e-9)
        ds = np.array([away[0] * RECOIL_AWAY, away[1] * RECOIL_AWAY, RECOIL_UP])
        dslave = float(np.linalg.norm(ds))
        unit = ds / dslave
        duration, dhand = self._plan(dslave, self.v_home, TOL_COARSE, tip, unit)
        end = self._send(arm, unit, dhand, duration, ds, jaw=jaw)
        self._recoiled[arm] = self.t
        self._quiet[arm] = end + self.wait
        self._wake = max(self._wake, end + self.wait)

    def _predicted_tip(self, arm: str) -> np.ndarray:
        """Seen tip plus the share rho of the believed motion not yet visible; with a predictive
        display, the ghost as seen."""
        if self.ghosts is not None:
            return self.ghosts[arm].target + self._ghost_noise[arm]
        tip = self.seen.tips[arm].copy()
        horizon = self.t - self.delay - 1.0 / 30.0
        inflight = np.zeros(3)
        for t0, dur, ds in self.sent[arm]:
            if t0 + dur <= horizon:
                continue
            seen_frac = min_jerk((horizon - t0) / dur) if dur > 0 else 1.0
            inflight += ds * (1.0 - seen_frac)
        self.sent[arm] = [x for x in self.sent[arm] if x[0] + x[1] > horizon - 1.0]
        return tip + self.p.rho * inflight
