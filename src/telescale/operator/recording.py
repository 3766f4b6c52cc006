"""Record any operator's master commands, every tick, as a replay CSV.

:class:`RecordingOperator` wraps an operator and keeps what it commands at every tick it acts (and
what it engages with, at t = 0), exactly (``repr`` floats). Replayed by the replay operator
(:mod:`telescale.operator.replay`) under the same scaling, the rows fall on the same ticks, so the
replay commands the same values at every tick: the same trial without the operator's own cost
(``telescale bench --replay``).
"""

from __future__ import annotations

import csv

import numpy as np

from telescale.io import atomic_path
from telescale.operator.base import BlockCommands, MasterCommand, Operator, Percept

__all__ = ["RecordingOperator"]

COLUMNS = ("t", "arm", "x", "y", "z", "jaw", "qw", "qx", "qy", "qz", "clutch")


class RecordingOperator(Operator):
    """``inner``'s commands, passed through unchanged and recorded tick by tick."""

    def __init__(self, inner: Operator) -> None:
        self.inner = inner
        self._t: list[np.ndarray] = []
        self._rows: dict[str, list[np.ndarray]] = {}

    def _keep(self, ts: np.ndarray, commands: dict[str, BlockCommands]) -> None:
        self._t.append(np.asarray(ts, dtype=float))
        for arm, c in commands.items():
            block = np.column_stack([c.position, c.jaw, c.quat, c.clutch.astype(float)])
            self._rows.setdefault(arm, []).append(block)

    @staticmethod
    def _block(cmds: dict[str, MasterCommand]) -> dict[str, BlockCommands]:
        return {
            a: BlockCommands(
                np.asarray(c.position, dtype=float)[None],
                np.asarray(c.quat, dtype=float)[None],
                np.array([c.jaw], dtype=float),
                np.array([c.clutch], dtype=bool),
            )
            for a, c in cmds.items()
        }

    def reset(self, percept: Percept) -> dict[str, MasterCommand]:
        out = self.inner.reset(percept)
        self._keep(np.array([0.0]), self._block(out))
        return out

    def act(self, t: float, percept: Percept) -> dict[str, MasterCommand]:
        out = self.inner.act(t, percept)
        self._keep(np.array([t]), self._block(out))
        return out

    def act_block(self, ts, percept):
        n, out = self.inner.act_block(ts, percept)
        self._keep(np.asarray(ts)[:n], out)
        return n, out

    def done(self) -> bool:
        return self.inner.done()

    @property
    def gave_up(self) -> bool:
        return bool(getattr(self.inner, "gave_up", False))

    @property
    def phase(self) -> str:
        return getattr(self.inner, "phase", "")

    def save_csv(self, path: str) -> int:
        """Write the recording as a replay CSV (atomically); return its rows."""
        ts = np.concatenate(self._t) if self._t else np.zeros(0)
        n = 0
        with atomic_path(path, ".csv") as tmp, open(tmp, "w", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(COLUMNS)
            for arm, blocks in self._rows.items():
                rows = np.concatenate(blocks)
                for t, r in zip(ts.tolist(), rows.tolist(), strict=True):
                    w.writerow([repr(t), arm, *map(repr, r[:8]), int(r[8])])
                    n += 1
        return n
