"""One arm's master-to-slave chain: master scaling -> command delay (d/2) -> slave scaling.

Stepped one sample at a time by :class:`ArmTeleop`; :func:`map_master_trajectory` runs the same
stepping code over a whole recorded master trajectory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from telescale.delay import one_way_samples
from telescale.errors import (
    ConfigError,
    as_points,
    as_vector,
    require,
    require_choice,
    require_finite,
    require_positive,
)
from telescale.scaling import ConstantScaling, PositionalScaling, SpeedFilter3, VelocityScaling

__all__ = [
    "MODES",
    "ArmTeleop",
    "ScalingConfig",
    "SlaveBlock",
    "SlaveCommand",
    "map_master_trajectory",
]

Mode = Literal["constant", "positional", "velocity"]
MODES: tuple[str, ...] = ("constant", "positional", "velocity")
IDENTITY_QUAT = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True, kw_only=True)
class ScalingConfig:
    """Which scaling policy a trial uses, with the paper's parameters as defaults.

    Attributes:
        mode: "constant" (Eq. 1), "positional" (Eq. 1 with scale, then Eqs. 3, 4, 7-11 on the slave
            side) or "velocity" (Eqs. 1, 5, 6).
        scale: constant master scale for "constant" and "positional" (paper: 0.3/0.2/0.1; 0.2 for
            positional).
        v1: velocity scaling base scale (paper 0.1).
        v2: velocity scaling bonus rate [s/m] (paper 100).
        vel_max_scale: optional cap on the velocity scale (None: the paper as written).
        k: positional scaling rate [1/m] (paper 100).
        min_scale: positional lower bound of scale_s (paper 0.5).
        max_scale: positional upper bound of scale_s (paper 1.0).
        peg_tops: peg-top centres [m] for positional scaling; required for that mode.
    """

    mode: Mode = "constant"
    scale: float = 0.2
    v1: float = 0.1
    v2: float = 100.0
    vel_max_scale: float | None = None
    k: float = 100.0
    min_scale: float = 0.5
    max_scale: float = 1.0
    peg_tops: tuple[tuple[float, float, float], ...] | None = None

    def __post_init__(self) -> None:
        require_choice("mode", self.mode, MODES)
        require_positive("scale", self.scale)
        # Build the policies once: this validates every parameter of the chosen mode.
        self.master_policy()
        if self.mode == "positional":
            require(
                self.peg_tops is not None,
                "peg_tops",
                None,
                "at least 3 peg tops for mode='positional'",
            )
            self.slave_policy()
        if self.peg_tops is not None:
            tops = as_points("peg_tops", self.peg_tops)
            object.__setattr__(self, "peg_tops", tuple(tuple(float(v) for v in p) for p in tops))

    def master_policy(self) -> ConstantScaling | VelocityScaling:
        """The master-side policy of Eq. 1."""
        if self.mode == "velocity":
            return VelocityScaling(v1=self.v1, v2=self.v2, max_scale=self.vel_max_scale)
        return ConstantScaling(scale=self.scale)

    def slave_policy(self) -> PositionalScaling | None:
        """The slave-side policy (None means identity, Eq. 2)."""
        if self.mode != "positional":
            return None
        return PositionalScaling(
            peg_tops=self.peg_tops,
            k=self.k,
            min_scale=self.min_scale,
            max_scale=self.max_scale,
        )

    def nominal_scale(self) -> float:
        """Total master-to-slave gain at rest (the scale an operator first expects)."""
        if self.mode == "velocity":
            return self.v1
        if self.mode == "positional":
            return self.scale * self.max_scale
        return self.scale


class SlaveCommand(NamedTuple):
    """What reaches the slave at one sample."""

    position: np.ndarray  # s[n], tool-tip target [m]
    quat: np.ndarray  # orientation target (w, x, y, z), one to one from the master, delayed
    jaw: float  # jaw angle [rad], unscaled, delayed
    scale_m: float  # master-side scale used at this sample (before the delay)
    scale_s: float  # slave-side scale used at this sample (1 for identity)


class ArmTeleop:
    """One arm's chain, stepped at ``rate_hz``: Eq. 1 -> delay of h = round(d f / 2) -> slave side."""

    def __init__(
        self,
        config: ScalingConfig,
        *,
        delay_s: float,
        rate_hz: float,
        initial_slave: np.ndarray,
        initial_master: np.ndarray | None = None,
        initial_quat: np.ndarray = IDENTITY_QUAT,
        initial_jaw: float = 0.0,
    ) -> None:
        require(isinstance(config, ScalingConfig), "config", config, "a ScalingConfig")
        self.config = config
        self.rate_hz = float(rate_hz)
        self.samples = one_way_samples(delay_s, rate_hz)
        self._master = config.master_policy()
        self._slave = config.slave_policy()
        self._is_velocity = isinstance(self._master, VelocityScaling)
        s0 = as_vector("initial_slave", initial_slave)
        m0 = s0 if initial_master is None else as_vector("initial_master", initial_master)
        q0 = as_vector("initial_quat", initial_quat, 4)
        require_finite("initial_jaw", initial_jaw)
        # The hot path runs on plain floats: 3-vectors as tuples, the delay line as a ring of
        # 8-tuples (s_m, orientation, jaw).
        self._m_prev = tuple(m0.tolist())
        self._filter = SpeedFilter3(rate_hz, self._m_prev)
        self._sm = tuple(s0.tolist())
        self._s = self._sm
        self._sm_delayed_prev = self._sm
        first = np.array([*self._sm, *q0.tolist(), float(initial_jaw)])
        self._line = np.tile(first, (max(self.samples, 1), 1))  # a ring; row _i is the oldest
        self._i = 0
        self._clutched = False
        self.speed = 0.0

    @property
    def target_master_side(self) -> np.ndarray:
        """s_m[n], the slave target computed on the master side (before the delay)."""
        return np.array(self._sm)

    def step(
        self,
        m: np.ndarray,
        quat: np.ndarray = IDENTITY_QUAT,
        jaw: float = 0.0,
        clutch: bool = False,
    ) -> SlaveCommand:
        """Advance one sample with master position m [m], orientation quat, jaw [rad], clutch."""
        arr = m if type(m) is np.ndarray else np.asarray(m, dtype=float)
        if arr.shape != (3,):
            raise ConfigError(f"master position {m!r} is invalid: expected 3 finite numbers")
        mx, my, mz = (float(v) for v in arr.tolist())
        if not math.isfinite(mx + my + mz):
            raise ConfigError(f"master position {m!r} is invalid: expected 3 finite numbers")
        q = quat.tolist() if type(quat) is np.ndarray else list(quat)
        if len(q) != 4 or not math.isfinite(q[0] + q[1] + q[2] + q[3] + jaw):
            raise ConfigError(
                f"master orientation {quat!r} / jaw {jaw!r} is invalid: expected finite values"
            )
        if clutch:
            # Clutch pressed: the hand moves freely, s_m holds (the dVRK's clutch pedal).
            self._clutched = True
            self._m_prev = (mx, my, mz)
            scale_m = 0.0
        else:
            if self._clutched:
                # Released: motion counts again from the last clutched sample, speed from zero.
                self._filter.reset(self._m_prev)
                self._clutched = False
            if self._is_velocity:
                self.speed = self._filter.speed(mx, my, mz)
            scale_m = self._master.scale_at(self.speed)
            px, py, pz = self._m_prev
            sx, sy, sz = self._sm
            self._sm = (sx + scale_m * (mx - px), sy + scale_m * (my - py), sz + scale_m * (mz - pz))
            self._m_prev = (mx, my, mz)
        packet = (*self._sm, q[0], q[1], q[2], q[3], float(jaw))
        if self.samples == 0:
            out = packet
        else:
            i = self._i
            out = tuple(self._line[i].tolist())
            self._line[i] = packet
            self._i = i + 1 if i + 1 < self.samples else 0
        sm_d = out[0:3]
        if self._slave is None:
            scale_s = 1.0
            self._s = sm_d
        else:
            scale_s = self._slave.scale_at(np.array(sm_d))
            (ax, ay, az), (bx, by, bz) = self._s, self._sm_delayed_prev
            self._s = (
                ax + scale_s * (sm_d[0] - bx),
                ay + scale_s * (sm_d[1] - by),
                az + scale_s * (sm_d[2] - bz),
            )
        self._sm_delayed_prev = sm_d
        return SlaveCommand(np.array(self._s), np.array(out[3:7]), out[7], scale_m, scale_s)


    def step_block(
        self, m: np.ndarray, quat: np.ndarray, jaw: np.ndarray, clutch: np.ndarray
    ) -> SlaveBlock:
        """:meth:`step` over consecutive samples: m (n, 3), quat (n, 4), jaw (n,), clutch (n,).

        The same arithmetic in the same order (differences, then running sums), so the same
        bits; a span with the clutch pressed or just released goes sample by sample."""
        n = len(m)
        if n == 0 or clutch.any() or self._clutched:
            rows = [self.step(m[k], quat[k], float(jaw[k]), bool(clutch[k])) for k in range(n)]
            return SlaveBlock(
                np.array([r.position for r in rows]).reshape(n, 3),
                np.array([r.quat for r in rows]).reshape(n, 4),
                np.array([r.jaw for r in rows]),
                np.array([r.scale_m for r in rows]),
                np.array([r.scale_s for r in rows]),
            )
        if not (np.isfinite(m).all() and np.isfinite(quat).all() and np.isfinite(jaw).all()):
            k = int(np.flatnonzero(~np.isfinite(np.column_stack([m, quat, jaw])).all(1))[0])
            raise ConfigError(
                f"master sample {k} (position {m[k]!r}, orientation {quat[k]!r}, jaw {jaw[k]!r})"
                " is invalid: expected finite values"
            )
        dm = np.diff(m, axis=0, prepend=np.array([self._m_prev]))
        if self._is_velocity:
            speeds = self._filter.speeds(m)
            self.speed = float(speeds[-1])
            p = self._master
            scale_m = p.v1 + p.v2 * speeds
            if p.max_scale is not None:
                scale_m = np.minimum(scale_m, p.max_scale)
        else:
            scale_m = np.full(n, self._master.scale_at(self.speed))
        sm = np.cumsum(np.concatenate([np.array([self._sm]), scale_m[:, None] * dm]), axis=0)[1:]
        self._sm = tuple(sm[-1].tolist())
        self._m_prev = tuple(m[-1].tolist())
        packets = np.column_stack([sm, quat, jaw])
        out = self._delay_block(packets)
        sm_d = out[:, 0:3]
        if self._slave is None:
            scale_s = np.ones(n)
            s = sm_d
        else:
            scale_s = self._slave.scale_at_many(sm_d)
            d = np.diff(sm_d, axis=0, prepend=np.array([self._sm_delayed_prev]))
            s = np.cumsum(np.concatenate([np.array([self._s]), scale_s[:, None] * d]), axis=0)[1:]
        self._s = tuple(s[-1].tolist())
        self._sm_delayed_prev = tuple(sm_d[-1].tolist())
        return SlaveBlock(s, out[:, 3:7], out[:, 7], scale_m, scale_s)

    def _delay_block(self, packets: np.ndarray) -> np.ndarray:
        """Push packets (n, 8) through the delay ring; return what comes out (n, 8)."""
        h = self.samples
        if h == 0:
            return packets
        n = len(packets)
        line, i = self._line, self._i
        order = np.concatenate([line[i:], line[:i]]) if i else line  # oldest first
        both = np.concatenate([order, packets])
        self._line = both[n:].copy()  # the newest h, oldest first
        self._i = 0
        return both[:n]


class SlaveBlock(NamedTuple):
    """What reaches the slave over consecutive samples (the arrays of :class:`SlaveCommand`)."""

    position: np.ndarray  # (n, 3)
    quat: np.ndarray  # (n, 4)
    jaw: np.ndarray  # (n,)
    scale_m: np.ndarray  # (n,)
    scale_s: np.ndarray  # (n,)


def map_master_trajectory(
    m: np.ndarray,
    *,
    mode: str,
    delay_s: float,
    rate_hz: float,
    initial_slave: np.ndarray,
    scale: float = 0.2,
    v1: float = 0.1,
    v2: float = 100.0,
    k: float = 100.0,
    min_scale: float = 0.5,
    max_scale: float = 1.0,
    peg_tops: np.ndarray | None = None,
    vel_max_scale: float | None = None,
) -> np.ndarray:
    """Map a master trajectory (N, 3) [m] to the slave positions s[n] (N, 3) [m] it commands."""
    pts = as_points("m", m)
    config = ScalingConfig(
        mode=mode,
        scale=scale,
        v1=v1,
        v2=v2,
        vel_max_scale=vel_max_scale,
        k=k,
        min_scale=min_scale,
        max_scale=max_scale,
        peg_tops=None if peg_tops is None else tuple(map(tuple, as_points("peg_tops", peg_tops))),
    )
    arm = ArmTeleop(
        config,
        delay_s=delay_s,
        rate_hz=rate_hz,
        initial_slave=initial_slave,
        initial_master=pts[0] if len(pts) else None,
    )
    out = np.empty_like(pts)
    for n in range(len(pts)):
        out[n] = arm.step(pts[n]).position
    return out
