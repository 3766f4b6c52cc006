"""A person at the master, over the network: :class:`NetworkOperator` listens for master packets.

It binds a UDP socket (loopback unless told otherwise), and at every control tick drains what
arrived, drops and counts what is not a valid, newer packet (:mod:`telescale.live.packets`), and
holds each arm's last accepted pose until the next. Every change it applies is recorded with its
tick time, so the person's input can be saved as a replay CSV (:meth:`save_replay`) and replayed,
bit for bit, under another scaling mode (``run_trial.py --operator replay``).
"""

from __future__ import annotations

import csv
import io
import socket

import numpy as np

from telescale import board as B
from telescale.errors import ConfigError
from telescale.io import atomic_path
from telescale.live.packets import MAX_PACKET, DvrkFrames, PacketCounts, PacketError, parse
from telescale.operator.base import MasterCommand, Operator, Percept

__all__ = ["DEFAULT_PORT", "NetworkOperator", "from_spec"]

DEFAULT_PORT = 47815
JAW_START = 0.6  # rad: the jaw is open until the person says otherwise


class NetworkOperator(Operator):
    """Master poses from UDP packets.

    Args:
        port: UDP port to listen on (0: any free port; see :attr:`address`).
        host: address to bind; loopback by default, "0.0.0.0" to accept other machines.
        initial_quat: per arm the tool's starting orientation (the masters' until a packet says).
        dvrk_frames: MTM base frame -> master frame, for the dVRK's packets.
    """

    def __init__(
        self,
        port: int = DEFAULT_PORT,
        host: str = "127.0.0.1",
        initial_quat: dict[str, np.ndarray] | None = None,
        dvrk_frames: DvrkFrames | None = None,
    ) -> None:
        if not (isinstance(port, int) and 0 <= port <= 65535):
            raise ConfigError(f"port={port!r} is invalid: expected 0..65535")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except OSError as e:
            self.sock.close()
            raise ConfigError(f"cannot listen on {host}:{port} ({e.strerror})") from None
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()
        self.counts = PacketCounts()
        self.frames = dvrk_frames or DvrkFrames()
        ident = np.array([1.0, 0.0, 0.0, 0.0])
        q0 = initial_quat or {}
        self._state = {
            a: [np.zeros(3), np.asarray(q0.get(a, ident), dtype=float).copy(), JAW_START, False]
            for a in B.ARMS
        }
        self._order: dict[str, float] = {}
        self._dvrk_origin: dict[str, np.ndarray] = {}
        self._done = False
        self._t = 0.0
        self.rows: list[tuple] = []  # (t, arm, x, y, z, jaw, qw, qx, qy, qz, clutch), applied
        self._last_row: dict[str, tuple] = {}
        self._row_t: dict[str, float] = {}
        self._last_t = 0.0

    # -- receiving --------------------------------------------------------------------------------

    def poll(self) -> int:
        """Apply every packet that has arrived; return how many were accepted."""
        got = 0
        while True:
            try:
                data = self.sock.recv(MAX_PACKET + 1)
            except BlockingIOError:
                return got
            except OSError:
                return got
            try:
                self._apply(parse(data, self.frames))
            except PacketError as e:
                self.counts.drop(e.reason)
                continue
            self.counts.accepted += 1
            got += 1

    def _apply(self, p) -> None:
        for key, value in p.order.items():
            last = self._order.get(key)
            if last is not None and value == last:
                raise PacketError("duplicate", f"{key} {value} again")
            if last is not None and value < last:
                raise PacketError("reordered", f"{key} {value} after {last}")
        for key, value in p.order.items():
            self._order[key] = value
        for arm, u in p.updates.items():
            st = self._state[arm]
            pos = u.position
            if p.source == "dvrk":  # motion counts from where the MTM was at its first packet
                origin = self._dvrk_origin.setdefault(arm, pos.copy())
                pos = pos - origin
            st[0] = pos
            if u.quat is not None:
                st[1] = u.quat
            if u.jaw is not None:
                st[2] = u.jaw
            if u.clutch is not None:
                st[3] = u.clutch
        if p.end:
            self._done = True

    # -- the Operator interface -------------------------------------------------------------------

    def reset(self, percept: Percept) -> dict[str, MasterCommand]:
        """Start from what has arrived so far (or the hands at the origin, jaws open)."""
        return self.act(0.0, percept)

    def act(self, t: float, percept: Percept) -> dict[str, MasterCommand]:
        """The latest accepted pose of each master at time t."""
        self.poll()
        self._t = t
        out = {}
        for arm, (pos, quat, jaw, clutch) in self._state.items():
            out[arm] = MasterCommand(pos, quat, jaw, clutch)
            self._record(t, arm, pos, quat, jaw, clutch)
        self._last_t = t
        return out

    def _record(self, t, arm, pos, quat, jaw, clutch) -> None:
        row = (*pos.tolist(), float(jaw), *quat.tolist(), int(bool(clutch)))
        last = self._last_row.get(arm)
        if last == row:
            return
        if last is not None and self._row_t[arm] < self._last_t:
            # Hold the previous value up to the tick before the change: a linear replay then
            # gives the same value at every tick.
            self.rows.append((self._last_t, arm, *last))
        self.rows.append((t, arm, *row))
        self._last_row[arm] = row
        self._row_t[arm] = t

    def done(self) -> bool:
        """True once the person sent ``end``."""
        return self._done

    @property
    def phase(self) -> str:
        """Packets so far."""
        c = self.counts
        return f"network {c.accepted} packets, {c.dropped} dropped"

    def close(self) -> None:
        """Stop listening."""
        self.sock.close()

    # -- the replay -------------------------------------------------------------------------------

    def replay_csv(self) -> str:
        """The applied master stream as a replay CSV (telescale.operator.replay's columns), with a
        final row per arm at the last tick so the replay runs as long."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["t", "arm", "x", "y", "z", "jaw", "qw", "qx", "qy", "qz", "clutch"])
        rows = list(self.rows)
        for arm, last in self._last_row.items():
            if self._row_t[arm] < self._last_t:
                rows.append((self._last_t, arm, *last))
        for r in sorted(rows, key=lambda r: (r[1], r[0])):
            w.writerow([repr(float(r[0])), r[1], *(repr(float(v)) for v in r[2:-1]), r[-1]])
        return buf.getvalue()

    def save_replay(self, path: str) -> None:
        """Write :meth:`replay_csv` atomically."""
        with atomic_path(path, ".csv") as tmp, open(tmp, "w") as f:
            f.write(self.replay_csv())


def from_spec(spec, env) -> NetworkOperator:
    """A person over UDP on the default port (the ``network`` entry of
    :mod:`telescale.operator.registry`); ``run_trial.py --live`` builds its own with the port
    and address it was given."""
    return NetworkOperator(initial_quat={a: env.world.down_quat() for a in env.world.arm_names})
