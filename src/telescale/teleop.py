"""One arm's master-to-slave chain: master scaling -> command delay (d/2) -> slave scaling.

Stepped one sample at a time by :class:`ArmTeleop`; :func:`map_master_trajectory` runs the same
stepping code over a whole recorded master trajectory.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from telescale.delay import DelayLine, one_way_samples
from telescale.errors import (
    ConfigError,
    as_points,
    as_vector,
    require,
    require_finite,
)
from telescale.scaling import (
    MODES,
    ConstantScaling,
    MasterScaling,
    Scaling,
    VelocityFilter,
    VelocityScaling,
)

__all__ = [
    "MODES",
    "ArmTeleop",
    "Scaling",
    "SlaveBlock",
    "SlaveCommand",
    "map_master_trajectory",
]

IDENTITY_QUAT = (1.0, 0.0, 0.0, 0.0)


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
        config: Scaling,
        *,
        rate_hz: float,
        initial_slave: np.ndarray,
        delay_s: float | None = None,
        channel: Callable[[np.ndarray], DelayLine] | None = None,
        initial_master: np.ndarray | None = None,
        initial_quat: np.ndarray = IDENTITY_QUAT,
        initial_jaw: float = 0.0,
    ) -> None:
        """Give either ``delay_s`` (the chain makes its own command delay of round(d f / 2)
        samples) or ``channel``, a factory of the command queue (``Link.command_channel``)."""
        require(isinstance(config, Scaling), "config", config, "a Scaling")
        require(
            (delay_s is None) != (channel is None),
            "delay_s",
            delay_s,
            "exactly one of delay_s and channel",
        )
        self.config = config
        self.rate_hz = float(rate_hz)
        if channel is None:
            samples = one_way_samples(delay_s, rate_hz)
            channel = lambda x0: DelayLine(samples, x0)  # noqa: E731
        self._master = config.master
        self._slave = config.slave
        self._is_velocity = bool(self._master.speed_dependent)
        s0 = as_vector("initial_slave", initial_slave)
        m0 = s0 if initial_master is None else as_vector("initial_master", initial_master)
        q0 = as_vector("initial_quat", initial_quat, 4)
        require_finite("initial_jaw", initial_jaw)
        self._m_prev = m0.copy()
        self._filter = VelocityFilter(rate_hz, m0)
        self._sm = s0.copy()
        self._s = s0.copy()
        self._sm_delayed_prev = s0.copy()
        self._packet = np.empty(8)
        self._line = channel(np.concatenate([s0, q0, [initial_jaw]]))
        self.samples = self._line.samples
        self._clutched = False
        self.speed = 0.0

    def set_slave(self, policy) -> None:
        """Change the slave-side policy from the next sample on (None: the identity); the
        Gym environment's action sets a plug-in slave policy's parameters this way."""
        if policy is not None:
            Scaling(ConstantScaling(), policy)  # checks it
        self._slave = policy

    def set_master(self, policy: MasterScaling) -> None:
        """Change the master-side policy from the next sample on (a controller that sets the
        scale as the trial runs: ``telescale.gym``). Motion counts on from where it is, the
        speed filter keeps its history."""
        if not isinstance(policy, ConstantScaling | VelocityScaling):
            Scaling(policy)  # the plug-in protocol's checks (telescale.policies)
        self._master = policy
        self._is_velocity = bool(policy.speed_dependent)

    @property
    def target_master_side(self) -> np.ndarray:
        """s_m[n], the slave target computed on the master side (before the delay)."""
        return self._sm.copy()

    def step(
        self,
        m: np.ndarray,
        quat: np.ndarray = IDENTITY_QUAT,
        jaw: float = 0.0,
        clutch: bool = False,
        other: np.ndarray | None = None,
    ) -> SlaveCommand:
        """Advance one sample with master position m [m], orientation quat, jaw [rad], clutch.
        ``other``: the other tool's position, for a slave policy that counts it as an obstacle
        (``needs_other``); ignored by the others."""
        m = np.asarray(m, dtype=float)
        if m.shape != (3,) or not math.isfinite(m[0] + m[1] + m[2]):
            raise ConfigError(f"master position {m!r} is invalid: expected 3 finite numbers")
        if len(quat) != 4 or not math.isfinite(quat[0] + quat[1] + quat[2] + quat[3] + jaw):
            raise ConfigError(
                f"master orientation {quat!r} / jaw {jaw!r} is invalid: expected finite values"
            )
        if clutch:
            # Clutch pressed: the hand moves freely, s_m holds (the dVRK's clutch pedal).
            self._clutched = True
            self._m_prev = m
            scale_m = 0.0
        else:
            if self._clutched:
                # Released: motion counts again from the last clutched sample, speed from zero.
                self._filter.reset(self._m_prev)
                self._clutched = False
            if self._is_velocity:
                vx, vy, vz = self._filter.update(m)
                self.speed = math.sqrt(vx * vx + vy * vy + vz * vz)
            scale_m = self._master.scale_at(self.speed)
            self._sm = self._sm + scale_m * (m - self._m_prev)
            self._m_prev = m
        pk = self._packet
        pk[0:3] = self._sm
        pk[3:7] = quat
        pk[7] = jaw
        out = self._line.push(pk)
        sm_d = out[0:3]
        if self._slave is None:
            scale_s = 1.0
            self._s = sm_d
        else:
            if other is not None and self._slave.needs_other:
                scale_s = self._slave.scale_at(sm_d, other)
            else:
                scale_s = self._slave.scale_at(sm_d)
            self._s = self._s + scale_s * (sm_d - self._sm_delayed_prev)
        self._sm_delayed_prev = sm_d
        return SlaveCommand(self._s, out[3:7], float(out[7]), scale_m, scale_s)

    @property
    def target(self) -> np.ndarray:
        """s[n], the slave target of the last sample (before the safety filter)."""
        return np.array(self._s, dtype=float)

    @property
    def needs_other(self) -> bool:
        """True when the slave policy counts the other tool as an obstacle."""
        return self._slave is not None and self._slave.needs_other

    def step_block(
        self, m: np.ndarray, quat: np.ndarray, jaw: np.ndarray, clutch: np.ndarray
    ) -> SlaveBlock:
        """:meth:`step` over consecutive samples: m (n, 3), quat (n, 4), jaw (n,), clutch (n,).

        The same arithmetic in the same order (differences, then running sums), so the same
        bits; a span with the clutch pressed or just released goes sample by sample."""
        n = len(m)
        if n == 0 or clutch.any() or self._clutched:
            rows = [self.step(m[k], quat[k], float(jaw[k]), bool(clutch[k])) for k in range(n)]
            return SlaveBlock.of(rows)
        if not (np.isfinite(m).all() and np.isfinite(quat).all() and np.isfinite(jaw).all()):
            k = int(np.flatnonzero(~np.isfinite(np.column_stack([m, quat, jaw])).all(1))[0])
            raise ConfigError(
                f"master sample {k} (position {m[k]!r}, orientation {quat[k]!r}, jaw {jaw[k]!r})"
                " is invalid: expected finite values"
            )
        dm = np.diff(m, axis=0, prepend=self._m_prev[None])
        if self._is_velocity:
            v = self._filter.update_many(m)
            speeds = np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2])
            self.speed = float(speeds[-1])
        else:
            speeds = np.full(n, self.speed)
        scale_m = self._master.scale_at_many(speeds)
        sm = np.cumsum(np.concatenate([self._sm[None], scale_m[:, None] * dm]), axis=0)[1:]
        self._sm = sm[-1].copy()
        self._m_prev = m[-1].copy()
        out = self._line.push_many(np.column_stack([sm, quat, jaw]))
        sm_d = out[:, 0:3]
        if self._slave is None:
            scale_s = np.ones(n)
            s = sm_d
        else:
            scale_s = self._slave.scale_at_many(sm_d)
            d = np.diff(sm_d, axis=0, prepend=self._sm_delayed_prev[None])
            s = np.cumsum(np.concatenate([self._s[None], scale_s[:, None] * d]), axis=0)[1:]
        self._s = s[-1].copy()
        self._sm_delayed_prev = sm_d[-1].copy()
        return SlaveBlock(s, out[:, 3:7], out[:, 7], scale_m, scale_s)


class SlaveBlock(NamedTuple):
    """What reaches the slave over consecutive samples (the arrays of :class:`SlaveCommand`)."""

    position: np.ndarray  # (n, 3)
    quat: np.ndarray  # (n, 4)
    jaw: np.ndarray  # (n,)
    scale_m: np.ndarray  # (n,)
    scale_s: np.ndarray  # (n,)

    @classmethod
    def of(cls, rows: list[SlaveCommand]) -> SlaveBlock:
        """The block of consecutive per-sample commands."""
        n = len(rows)
        return cls(
            np.array([r.position for r in rows]).reshape(n, 3),
            np.array([r.quat for r in rows]).reshape(n, 4),
            np.array([r.jaw for r in rows]),
            np.array([r.scale_m for r in rows]),
            np.array([r.scale_s for r in rows]),
        )


def map_master_trajectory(
    m: np.ndarray,
    *,
    mode: str,
    delay_s: float,
    rate_hz: float,
    initial_slave: np.ndarray,
    **params: float | np.ndarray | None,
) -> np.ndarray:
    """Map a master trajectory (N, 3) [m] to the slave positions s[n] (N, 3) [m] it commands.

    ``params`` are the mode's parameters (see :meth:`Scaling.from_params`: scale; v1, v2,
    vel_max_scale; k, min_scale, max_scale, peg_tops); those not given, or None, take the
    paper's values."""
    pts = as_points("m", m)
    given = {k: v for k, v in params.items() if v is not None}
    if "peg_tops" in given:
        given["peg_tops"] = tuple(map(tuple, as_points("peg_tops", given["peg_tops"])))
    arm = ArmTeleop(
        Scaling.from_params(mode, **given),
        delay_s=delay_s,
        rate_hz=rate_hz,
        initial_slave=initial_slave,
        initial_master=pts[0] if len(pts) else None,
    )
    out = np.empty_like(pts)
    for n in range(len(pts)):
        out[n] = arm.step(pts[n]).position
    return out
