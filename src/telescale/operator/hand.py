"""The hand: the task's poses and tolerances on the slave side, a hand's state, its steady motion between submovements, and the wrist's slow twist."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from telescale import board as B
from telescale.operator.motion import (
    Submovement,
    min_jerk_many,
    slerp,
)

INF = math.inf
_DRIFT_DT = 0.01  # update period of the hands' drift [s]


HOME_GAIN = 0.2

# Task constants (slave side, metres / radians).
APPROACH = 0.012  # hover above the grasp pose before descending
CLEAR_Z = B.PEG_HEIGHT + 0.008  # tip height that clears every peg when moving across the board
LIFT_Z = B.PEG_HEIGHT + 0.016  # tip height that carries a hanging ring clear of the pegs
HANDOFF_CENTRE = np.array([0.05, 0.05, 0.036])
JAW_OPEN = 0.22
JAW_WIDE = 0.5
JAW_CLOSED = -0.3
JAW_RELEASE = 0.25
JAW_FULL = 2 * 0.698  # the jaws' full opening: each jaw's actuator range (assets/psm_mjcf), twice
GRIP_REST = JAW_FULL  # the jaw a released master grip commands: its spring opens it fully
TOL_COARSE = 0.0018
TOL_FINE = 0.0003
TOL_PLACE = 0.0008


@dataclass
class _Hand:
    pos: np.ndarray
    quat0: np.ndarray
    quat1: np.ndarray
    move: Submovement | None = None
    jaw: float = 0.6
    clutch: bool = False
    steady: tuple[np.ndarray, np.ndarray] | None = None  # (quat, its slerp with itself)
    grip_from: float = math.inf  # when the grip closed and held since (grip_slack), else inf


def _steady(h: _Hand, s: float) -> np.ndarray:
    """slerp(q, q, s) for a move that keeps its orientation q, computed once per orientation.

    For a unit q it is slerp's linear branch with q1 - q0 = 0, the same arithmetic, so the same
    bits whatever s; anything else goes to slerp.
    """
    q1 = h.quat1
    if h.steady is None or h.steady[0] is not q1:
        q = q1 + 0.0
        h.steady = (q1, q / math.sqrt(q.dot(q)) if float(q1 @ q1) > 0.9995 else None)
    return slerp(q1, q1, s) if h.steady[1] is None else h.steady[1]


def _settle(h: _Hand, t: float) -> None:
    """Finish a hand's move if it has ended by time t: the hand rests at its end state."""
    if h.move is not None and t >= h.move.t1:
        h.pos, h.jaw, h.clutch = h.move.p1.copy(), h.move.jaw1, False
        h.quat0 = h.quat1
        h.move = None


def _rotvec_quats(r: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of the rotation vectors r (n, 3) [rad]: (n, 4)."""
    th = np.sqrt((r * r).sum(axis=1))
    safe = np.where(th > 1e-12, th, 1.0)
    k = np.where(th > 1e-12, np.sin(0.5 * th) / safe, 0.5)
    return np.column_stack([np.cos(0.5 * th), r * k[:, None]])


def _quat_mul_many(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Hamilton products a * b of quaternions (w, x, y, z), (n, 4) each."""
    w1, x1, y1, z1 = a.T
    w2, x2, y2, z2 = b.T
    return np.column_stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


@dataclass
class _Twist:
    """One hand's orientation drift: the walk so far (and its history, one row per drift step)
    and the correction the operator applies, blended over the submovement that makes it."""

    walk: np.ndarray
    history: list[np.ndarray]
    c0: np.ndarray
    c1: np.ndarray
    t0: float = 0.0
    dur: float = 1.0

    def correction(self, ts: np.ndarray) -> np.ndarray:
        """The correction at each time of ts: (n, 3)."""
        s = min_jerk_many((ts - self.t0) / self.dur)
        return self.c0[None] + s[:, None] * (self.c1 - self.c0)[None]

    def seen(self, t: float) -> np.ndarray:
        """The walk as it was at time t (zero before the trial)."""
        k = math.floor(t / _DRIFT_DT + 1e-9)
        if k < 0 or not self.history:
            return np.zeros(3)
        return self.history[min(k, len(self.history) - 1)]
