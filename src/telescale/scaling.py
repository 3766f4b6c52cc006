"""The paper's motion scaling policies (Richter, Orosco, Yip; Eqs. 1 and 3-11).

Master side (before the command delay line), Eq. 1::

    s_m[n] = scale_m * (m[n] - m[n-1]) + s_m[n-1]

with ``scale_m`` constant (:class:`ConstantScaling`) or growing with the filtered hand speed
(:class:`VelocityScaling`, Eqs. 5 and 6). Slave side (after the delay line), either identity (Eq. 2,
``s[n] = s_m[n-h]``) or positional scaling (:class:`PositionalScaling`, Eqs. 3, 4 and 7-11), which
slows the slave near the pegs. Only translation is scaled; orientation maps one to one.

All quantities are SI: positions in metres, speeds in metres per second, ``k`` in 1/m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, Literal, get_args

import numpy as np

from telescale import board as B
from telescale.errors import ConfigError, as_points, require, require_finite, require_positive

__all__ = [
    "ALL_MODES",
    "MODES",
    "ArmAwarePositionalScaling",
    "ConstantScaling",
    "MasterScaling",
    "PositionalScaling",
    "Scaling",
    "SlaveScaling",
    "VELOCITY_UNITS",
    "VelocityFilter",
    "VelocityScaling",
    "VelocityUnit",
    "fit_peg_plane",
    "mode_params",
    "parse_mode",
]

Mode = Literal[
    "constant",
    "positional",
    "velocity",
    "velocity-positional",
    "positional-arms",
    "velocity-positional-arms",
]
ALL_MODES: tuple[str, ...] = get_args(Mode)
MODES: tuple[str, ...] = ("constant", "positional", "velocity")  # the paper's three


@dataclass(frozen=True, kw_only=True)
class ConstantScaling:
    """Eq. 1 with a constant ``scale_m``.

    Attributes:
        scale: master-to-slave translation gain, > 0 (the paper uses 0.3, 0.2, 0.1).
    """

    scale: float = 0.2
    side: ClassVar[str] = "master"
    speed_dependent: ClassVar[bool] = False  # scale_at ignores the speed

    def __post_init__(self) -> None:
        require_positive("scale", self.scale)

    def scale_at(self, speed: float) -> float:
        """Return scale_m for a filtered master speed in [m/s] (ignored here)."""
        return self.scale

    def scale_at_many(self, speeds: np.ndarray) -> np.ndarray:
        """:meth:`scale_at` of every speed."""
        return np.full(len(speeds), self.scale)


VelocityUnit = Literal["per_ms", "si"]
VELOCITY_UNITS: tuple[str, ...] = get_args(VelocityUnit)


@dataclass(frozen=True, kw_only=True)
class VelocityScaling:
    """Eqs. 1 and 5: ``scale_m = v1 + v2 * ||mdot||``, optionally capped at ``max_scale``.

    The speed is the Eq. 6 filtered master speed (see :class:`VelocityFilter`), in one of two units:

    - ``"per_ms"`` (default): master displacement per 1 ms teleoperation sample [m], the Eq. 6
      average of per-sample displacements at the dVRK's 1 kHz period. In SI terms ``v2`` x 1 ms
      (0.1 s/m for the paper's v2 = 100) on the speed in m/s, whatever the control rate. It is the
      reading under which the paper's text holds: a scale near v1 in slow, precise motion, larger
      in large motions, never magnifying (the project owners' decision, issue 13).
    - ``"si"``: metres per second, the paper's v2 = 100 read literally in s/m. Tremor alone then
      gives 0.7 at rest and ordinary moves 5-50; ``max_scale`` bounds that reading.

    Attributes:
        v1: base scale (dimensionless), > 0. Paper: 0.1.
        v2: bonus rate [s/m, or 1/m of per-sample displacement with ``per_ms``], >= 0. Paper: 100.
        max_scale: optional upper bound on scale_m, >= v1.
        velocity_unit: the unit of ``||mdot||`` that v2 multiplies.
    """

    v1: float = 0.1
    v2: float = 100.0
    max_scale: float | None = None
    velocity_unit: VelocityUnit = "per_ms"
    side: ClassVar[str] = "master"
    speed_dependent: ClassVar[bool] = True

    def __post_init__(self) -> None:
        require_positive("v1", self.v1)
        require_finite("v2", self.v2, "a finite number >= 0")
        require(self.v2 >= 0, "v2", self.v2, "a finite number >= 0")
        if self.max_scale is not None:
            require_finite("max_scale", self.max_scale, f"None or a finite number >= v1={self.v1}")
            require(
                self.max_scale >= self.v1, "max_scale", self.max_scale, f"None or >= v1={self.v1}"
            )
        require(
            self.velocity_unit in VELOCITY_UNITS,
            "velocity_unit",
            self.velocity_unit,
            f"one of {', '.join(VELOCITY_UNITS)}",
        )

    @property
    def gain(self) -> float:
        """The bonus rate on the speed in m/s [s/m]: v2, or v2 x 1 ms with ``per_ms``."""
        return self.v2 / 1000.0 if self.velocity_unit == "per_ms" else self.v2

    def scale_at(self, speed: float) -> float:
        """Return scale_m for a filtered master speed in [m/s] (Eq. 5)."""
        s = self.v1 + self.gain * speed
        if self.max_scale is not None and s > self.max_scale:
            return self.max_scale
        return s

    def scale_at_many(self, speeds: np.ndarray) -> np.ndarray:
        """:meth:`scale_at` of every speed (the same arithmetic, elementwise)."""
        s = self.v1 + self.gain * speeds
        return s if self.max_scale is None else np.minimum(s, self.max_scale)


class VelocityFilter:
    """Eq. 6: ``mdot[n] = (m[n] + m[n-1] - m[n-2] - m[n-3]) / (4 / f_s)``.

    This is the 0.25/0.5/0.25 weighted mean of the last three single-step velocities. Samples before
    the first repeat the first, so the velocity starts at zero.
    """

    __slots__ = ("_h1", "_h2", "_h3", "_gain")

    def __init__(self, rate_hz: float, m0: np.ndarray) -> None:
        require_positive("rate_hz", rate_hz)
        self._gain = rate_hz / 4.0
        self.reset(m0)

    def reset(self, m0: np.ndarray) -> None:
        """Forget the history: every earlier sample equals ``m0``."""
        m0 = np.array(m0, dtype=float)
        self._h1 = m0
        self._h2 = m0
        self._h3 = m0

    def update_many(self, m: np.ndarray) -> np.ndarray:
        """:meth:`update` each row of m (n, dim) in turn; return the velocities (n, dim)."""
        ext = np.concatenate([np.array([self._h3, self._h2, self._h1]), m])
        v = (ext[3:] + ext[2:-1] - ext[1:-2] - ext[:-3]) * self._gain
        self._h3, self._h2, self._h1 = ext[-3].copy(), ext[-2].copy(), ext[-1].copy()
        return v

    def update(self, m: np.ndarray) -> np.ndarray:
        """Push the sample m[n] and return the filtered velocity [m/s]."""
        v = (m + self._h1 - self._h2 - self._h3) * self._gain
        self._h3 = self._h2
        self._h2 = self._h1
        self._h1 = m
        return v


def fit_peg_plane(peg_tops: np.ndarray) -> tuple[float, float, float]:
    """Least-squares plane ``a x + b y + z = c`` through the peg tops (Eqs. 7 and 8)."""
    tops = as_points("peg_tops", peg_tops)
    require(len(tops) >= 3, "peg_tops", f"{len(tops)} points", "at least 3 peg tops")
    a_mat = np.column_stack([tops[:, 0], tops[:, 1], -np.ones(len(tops))])
    coef, *_ = np.linalg.lstsq(a_mat, -tops[:, 2], rcond=None)
    a, b, c = (float(x) for x in coef)
    return a, b, c


@dataclass(frozen=True, kw_only=True)
class PositionalScaling:
    """Eqs. 3 and 4 on the slave side: ``scale_s = min(max_scale, max(min_scale, k * r))``.

    ``r`` (Eqs. 9-11) is the distance, measured within the least-squares plane through the peg tops
    (Eqs. 7, 8), from the projected delayed target ``s_m[n - h]`` to the nearest projected peg top.

    Note on Eq. 10: as printed, ``s_p = s_m - [0 0 c] - proj_e(s_m)`` projects through the origin and
    then shifts by ``c`` along z, which is not a point of the plane unless it is horizontal through the
    origin. We implement the stated intent: orthogonal projection of both the target and each peg top
    onto the plane, and the Euclidean distance between the projections. On a horizontal board this
    equals the paper's "minimum 2D distance" in a bird's-eye view.

    Attributes:
        peg_tops: (N >= 3, 3) peg-top centres [m] in the board frame (default: the board's four).
        k: rate of change of scale_s with distance [1/m]. Paper: 100.
        min_scale: lower bound of scale_s. Paper: 0.5.
        max_scale: upper bound of scale_s. Paper: 1.0.
    """

    peg_tops: tuple[tuple[float, float, float], ...] = field(
        default_factory=lambda: tuple(map(tuple, B.peg_tops()))
    )
    k: float = 100.0
    min_scale: float = 0.5
    max_scale: float = 1.0
    side: ClassVar[str] = "slave"
    needs_other: ClassVar[bool] = False  # scale_at takes the other tool's position too
    _normal: np.ndarray = field(init=False, repr=False, compare=False)
    _tops: np.ndarray = field(init=False, repr=False, compare=False)
    _basis: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _tops2d: tuple[tuple[float, float], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        tops = as_points("peg_tops", self.peg_tops)
        require(len(tops) >= 3, "peg_tops", f"{len(tops)} points", "at least 3 peg tops")
        require_positive("k", self.k)
        require_positive("min_scale", self.min_scale)
        require_positive("max_scale", self.max_scale)
        require(
            self.min_scale <= self.max_scale,
            "min_scale",
            self.min_scale,
            f"<= max_scale={self.max_scale}",
        )
        a, b, _ = fit_peg_plane(tops)
        n = np.array([a, b, 1.0])
        object.__setattr__(self, "peg_tops", tuple(tuple(float(v) for v in p) for p in tops))
        n = n / np.linalg.norm(n)
        # An orthonormal basis (u, v) of the plane: in-plane distances are 2D distances in it.
        u = np.cross(n, [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        object.__setattr__(self, "_normal", n)
        object.__setattr__(self, "_tops", tops)
        object.__setattr__(self, "_basis", tuple(float(x) for x in (*u, *v)))
        object.__setattr__(self, "_tops2d", tuple((float(p @ u), float(p @ v)) for p in tops))

    @property
    def plane(self) -> tuple[float, float, float]:
        """The fitted plane coefficients (a, b, c) of ``a x + b y + z = c``."""
        return fit_peg_plane(self._tops)

    def distance(self, point: np.ndarray) -> float:
        """In-plane distance r [m] from a target point to the nearest peg top (Eqs. 9-11)."""
        x, y, z = float(point[0]), float(point[1]), float(point[2])
        ux, uy, uz, vx, vy, vz = self._basis
        pu = ux * x + uy * y + uz * z
        pv = vx * x + vy * y + vz * z
        best = math.inf
        for tu, tv in self._tops2d:
            du = pu - tu
            dv = pv - tv
            d2 = du * du + dv * dv
            if d2 < best:
                best = d2
        return math.sqrt(best)

    def scale_at_many(self, points: np.ndarray) -> np.ndarray:
        """:meth:`scale_at` of every row of points (n, 3): the same arithmetic, elementwise."""
        x, y, z = points[:, 0], points[:, 1], points[:, 2]
        ux, uy, uz, vx, vy, vz = self._basis
        pu = ux * x + uy * y + uz * z
        pv = vx * x + vy * y + vz * z
        best = np.full(len(points), math.inf)
        for tu, tv in self._tops2d:
            du = pu - tu
            dv = pv - tv
            best = np.minimum(best, du * du + dv * dv)
        return np.minimum(self.max_scale, np.maximum(self.min_scale, self.k * np.sqrt(best)))

    def scale_at(self, point: np.ndarray) -> float:
        """Return scale_s for the delayed master target ``s_m[n - h]`` (Eq. 3)."""
        s = self.k * self.distance(point)
        return min(self.max_scale, max(self.min_scale, s))

    def scale_map(self, xs: np.ndarray, ys: np.ndarray, z: float | None = None) -> np.ndarray:
        """scale_s on a grid of board x, y [m] (Fig. 4); z defaults to the mean peg-top height."""
        zz = float(np.mean(self._tops[:, 2])) if z is None else z
        gx, gy = np.meshgrid(np.asarray(xs, float), np.asarray(ys, float))
        pts = np.stack([gx, gy, np.full_like(gx, zz)], axis=-1).reshape(-1, 3)
        diff = self._tops[None, :, :] - pts[:, None, :]
        along = diff @ self._normal
        inplane = diff - along[..., None] * self._normal
        r = np.sqrt(np.min(np.sum(inplane**2, axis=-1), axis=1))
        return np.clip(self.k * r, self.min_scale, self.max_scale).reshape(gx.shape)


@dataclass(frozen=True, kw_only=True)
class ArmAwarePositionalScaling(PositionalScaling):
    """Positional scaling that counts the other tool as an obstacle, the fix the paper's discussion
    asks for (its hand-off drops and stretches under positional scaling): ``r`` is the in-plane
    distance to the nearest peg top or to the other tool's tip, whichever is nearer, so the slave
    slows near the other arm as it does near a peg. In-plane (bird's-eye), as Eqs. 9-11 measure
    the pegs. Without the other tool's position it is :class:`PositionalScaling`."""

    needs_other: ClassVar[bool] = True

    def distance(self, point: np.ndarray, other: np.ndarray | None = None) -> float:
        """In-plane distance r [m] to the nearest peg top or to ``other``."""
        r = super().distance(point)
        if other is None:
            return r
        ux, uy, uz, vx, vy, vz = self._basis
        dx, dy, dz = (float(point[i]) - float(other[i]) for i in range(3))
        du = ux * dx + uy * dy + uz * dz
        dv = vx * dx + vy * dy + vz * dz
        return min(r, math.sqrt(du * du + dv * dv))

    def scale_at(self, point: np.ndarray, other: np.ndarray | None = None) -> float:
        """scale_s for the delayed target, with the other tool at ``other`` (Eq. 3)."""
        s = self.k * self.distance(point, other)
        return min(self.max_scale, max(self.min_scale, s))


MasterScaling = ConstantScaling | VelocityScaling
SlaveScaling = PositionalScaling | None

# Which policy each flat parameter belongs to (the flat record of Scaling.to_dict and the CLI).
_MASTER_PARAMS = {
    "constant": ("scale",),
    "velocity": ("v1", "v2", "vel_max_scale", "velocity_unit"),
}
_SLAVE_PARAMS = ("k", "min_scale", "max_scale", "peg_tops")
#: Every mode's (master kind, slave kind): the one place a mode's name is read.
_MODE_PARTS: dict[str, tuple[str, str | None]] = {
    "constant": ("constant", None),
    "positional": ("constant", "positional"),
    "velocity": ("velocity", None),
    "velocity-positional": ("velocity", "positional"),
    "positional-arms": ("constant", "positional-arms"),
    "velocity-positional-arms": ("velocity", "positional-arms"),
}


def parse_mode(mode: object) -> tuple[str, str | None]:
    """A mode's master policy (``constant`` or ``velocity``) and slave policy (None,
    ``positional`` or ``positional-arms``); ConfigError for a name that is no mode."""
    if not isinstance(mode, str) or mode not in _MODE_PARTS:
        raise ConfigError(f"mode={mode!r} is invalid: expected one of {', '.join(ALL_MODES)}")
    return _MODE_PARTS[mode]


def mode_params(mode: str) -> tuple[str, ...]:
    """The flat parameters (:data:`PARAMS`) a mode takes: its master policy's, then its slave
    policy's."""
    master, slave = parse_mode(mode)
    return _MASTER_PARAMS[master] + (_SLAVE_PARAMS if slave is not None else ())


PARAMS = (
    "scale",
    "v1",
    "v2",
    "vel_max_scale",
    "velocity_unit",
    "k",
    "min_scale",
    "max_scale",
    "peg_tops",
)


@dataclass(frozen=True)
class Scaling:
    """A trial's motion scaling: the master-side policy of Eq. 1 and the slave-side policy after
    the delay line (None: identity, Eq. 2). Translation only; orientation maps one to one.

    Attributes:
        master: :class:`ConstantScaling` or :class:`VelocityScaling` (Eqs. 5, 6).
        slave: :class:`PositionalScaling` (Eqs. 3, 4, 7-11) or None.
    """

    master: MasterScaling = field(default_factory=ConstantScaling)
    slave: SlaveScaling = None

    def __post_init__(self) -> None:
        if not isinstance(self.master, ConstantScaling | VelocityScaling):
            _check_plugin("master", self.master)
        if self.slave is not None and not isinstance(self.slave, PositionalScaling):
            _check_plugin("slave", self.slave)

    @property
    def custom(self) -> bool:
        """Whether a side runs a plug-in policy (:mod:`telescale.policies`)."""
        return not isinstance(self.master, ConstantScaling | VelocityScaling) or not (
            self.slave is None or isinstance(self.slave, PositionalScaling)
        )

    @property
    def mode(self) -> str:
        """constant, positional (constant master, positional slave), velocity, or
        velocity-positional (both), with ``-arms`` for a slave policy that counts the other
        tool; ``custom`` with a plug-in policy on either side."""
        if self.custom:
            return "custom"
        velocity = isinstance(self.master, VelocityScaling)
        if self.slave is None:
            return "velocity" if velocity else "constant"
        mode = "velocity-positional" if velocity else "positional"
        return f"{mode}-arms" if self.slave.needs_other else mode  # type: ignore[return-value]

    @property
    def family(self) -> str:
        """The mode whose practice this scaling shares: ``velocity`` for a velocity master side,
        else ``positional`` with a slave policy, else ``constant``."""
        if self.custom:
            speed = bool(self.master.speed_dependent)
        else:
            speed = parse_mode(self.mode)[0] == "velocity"
        return "velocity" if speed else ("positional" if self.slave is not None else "constant")

    def nominal_scale(self) -> float:
        """Total master-to-slave gain at rest (the scale an operator first expects)."""
        m = self.master
        if isinstance(m, VelocityScaling):
            base = m.v1
        elif isinstance(m, ConstantScaling):
            base = m.scale
        else:
            base = float(m.scale_at(0.0))
        return base if self.slave is None else base * self.slave.max_scale

    @classmethod
    def from_params(cls, mode: str = "constant", **params: object) -> Scaling:
        """The scaling of a mode with some of its flat parameters (scale, v1, v2, vel_max_scale,
        k, min_scale, max_scale, peg_tops); the others take the paper's values, the policies'
        defaults. A parameter the mode does not use is an error."""
        master_kind, slave_kind = parse_mode(mode)
        velocity = master_kind == "velocity"
        positional = slave_kind is not None
        own = mode_params(mode)
        unknown = sorted(set(params) - set(PARAMS))
        wrong = sorted(k for k in params if k in PARAMS and k not in own)
        if unknown or wrong:
            raise ConfigError(
                f"{(unknown or wrong)[0]}={params[(unknown or wrong)[0]]!r} does not apply to "
                f"mode {mode!r}: it takes {', '.join(own)}"
            )
        if velocity:
            kw = {
                "v1": "v1",
                "v2": "v2",
                "vel_max_scale": "max_scale",
                "velocity_unit": "velocity_unit",
            }
            master: MasterScaling = VelocityScaling(
                **{kw[k]: v for k, v in params.items() if k in kw}  # type: ignore[arg-type]
            )
        else:
            master = ConstantScaling(**{k: v for k, v in params.items() if k == "scale"})  # type: ignore[arg-type]
        slave = None
        if positional:
            kind = (
                ArmAwarePositionalScaling if slave_kind == "positional-arms" else PositionalScaling
            )
            slave = kind(
                **{k: v for k, v in params.items() if k in _SLAVE_PARAMS}  # type: ignore[arg-type]
            )
        return cls(master, slave)

    def to_dict(self) -> dict:
        """The flat record results carry (format 1): ``mode`` and every parameter, those of the
        policies not in use at the policies' defaults, ``peg_tops`` only with a slave policy.
        A scaling with a plug-in policy is ``{"mode": "custom", "master": ..., "slave": ...}``,
        each side ``{"policy": "module:Name", "params": {...}}`` (None: the identity)."""
        if self.custom:
            return {
                "mode": "custom",
                "master": _side_dict(self.master),
                "slave": _side_dict(self.slave),
            }
        c, v, p = ConstantScaling(), VelocityScaling(), _default_positional()
        m, s = self.master, self.slave
        vel = m if isinstance(m, VelocityScaling) else v
        pos = s if s is not None else p
        return {
            "mode": self.mode,
            "scale": m.scale if isinstance(m, ConstantScaling) else c.scale,
            "v1": vel.v1,
            "v2": vel.v2,
            "vel_max_scale": vel.max_scale,
            "velocity_unit": vel.velocity_unit,
            "k": pos.k,
            "min_scale": pos.min_scale,
            "max_scale": pos.max_scale,
            "peg_tops": None if s is None else [list(t) for t in s.peg_tops],
        }

    @classmethod
    def from_dict(cls, d: dict) -> Scaling:
        """The inverse of :meth:`to_dict`. A velocity record without ``velocity_unit`` predates it
        and was the literal SI reading."""
        mode = d.get("mode", "constant")
        if mode == "custom":
            return cls(_side_of(d.get("master"), "master"), _side_of(d.get("slave"), "slave"))
        velocity = parse_mode(mode)[0] == "velocity"
        params = {k: d[k] for k in mode_params(mode) if k in d}
        if velocity and "velocity_unit" not in d:
            params["velocity_unit"] = "si"
        if params.get("peg_tops") is None:
            params.pop("peg_tops", None)
        return cls.from_params(mode, **params)


def _check_plugin(side: str, policy: object) -> None:
    from telescale.policies import check_policy, policy_path, policy_side

    check_policy(policy)
    if policy_side(policy) != side:
        raise ConfigError(
            f"{side}={policy_path(policy)!r} is invalid: it is a {policy_side(policy)} policy"
        )


def _side_dict(policy: object) -> dict | None:
    from telescale.policies import policy_params, policy_path

    if policy is None:
        return None
    return {"policy": policy_path(policy), "params": policy_params(policy)}


def _side_of(d: object, side: str):
    from telescale.policies import make_policy

    if d is None and side == "slave":
        return None
    if not (isinstance(d, dict) and isinstance(d.get("policy"), str)):
        raise ConfigError(
            f"scaling {side}={d!r} is invalid: expected {{'policy': ..., 'params': ...}}"
        )
    params = d.get("params") or {}
    if "peg_tops" in params and params["peg_tops"] is not None:
        params = {**params, "peg_tops": tuple(map(tuple, params["peg_tops"]))}
    return make_policy(d["policy"], **params)


_POSITIONAL_DEFAULT: list[PositionalScaling] = []


def _default_positional() -> PositionalScaling:
    if not _POSITIONAL_DEFAULT:
        _POSITIONAL_DEFAULT.append(PositionalScaling())
    return _POSITIONAL_DEFAULT[0]
