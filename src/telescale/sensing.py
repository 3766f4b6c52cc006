"""Turn the World's state into an :class:`Observation`: plain values, no MuJoCo objects.

Contacts are the ones :meth:`World.step` saw since the previous observation (so a flicker between
two observations is not lost). Only an instrument's own geoms count as the instrument touching
something: a held ring that touches a peg is the ring's contact, not the instrument's.

"Threaded" is geometric: the ring's loop, projected on the board plane, winds once around the peg's
axis, and the whole ring lies below the peg's top.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from telescale import board as B
from telescale.errors import ConfigError

__all__ = ["Observation", "PegObs", "RingObs", "observe", "winding_number"]

_BOARD, _PEG, _RING, _INSTRUMENT = 1, 2, 3, 4


@dataclass(frozen=True)
class RingObs:
    """One ring at one instant.

    Attributes:
        name: ring name ("ring_front", "ring_back").
        holders: arms whose grasp holds it.
        strain: centreline strain (length / rest length - 1).
        touches_peg: the ring touched any peg since the last observation.
        threaded_on: the peg it is threaded on, or None.
        touches_board: the ring touched the board since the last observation.
    """

    name: str
    holders: frozenset[str]
    strain: float
    touches_peg: bool
    threaded_on: str | None
    touches_board: bool


@dataclass(frozen=True)
class PegObs:
    """One peg at one instant: top displacement from rest [m], tilt [rad], weld broken."""

    name: str
    displacement: float
    tilt: float
    broken: bool


@dataclass(frozen=True)
class Observation:
    """What the scorer sees at one instant (time in seconds)."""

    time: float
    instrument_peg: frozenset[tuple[str, str]]  # (arm, peg) pairs in contact
    instrument_ground: frozenset[str]  # arms touching the board
    rings: tuple[RingObs, ...]
    pegs: tuple[PegObs, ...]

    def to_dict(self) -> dict:
        """A JSON-ready dict (see :meth:`from_dict`)."""
        return {
            "t": self.time,
            "instrument_peg": sorted([a, p] for a, p in self.instrument_peg),
            "instrument_ground": sorted(self.instrument_ground),
            "rings": {
                r.name: {
                    "holders": sorted(r.holders),
                    "strain": r.strain,
                    "touches_peg": r.touches_peg,
                    "threaded_on": r.threaded_on,
                    "touches_board": r.touches_board,
                }
                for r in self.rings
            },
            "pegs": {
                p.name: {"displacement": p.displacement, "tilt": p.tilt, "broken": p.broken}
                for p in self.pegs
            },
        }

    @classmethod
    def from_dict(
        cls,
        d: dict,
        rings: tuple[str, ...] = ("ring_front", "ring_back"),
        pegs: tuple[str, ...] = (
            "peg_front_left",
            "peg_back_left",
            "peg_front_right",
            "peg_back_right",
        ),
    ) -> Observation:
        """Build from a dict; rings and pegs left out take resting defaults (unheld, unstrained,
        untouched, peg at rest). Unknown keys are an error."""
        extra = set(d) - {"t", "instrument_peg", "instrument_ground", "rings", "pegs"}
        if extra:
            raise ConfigError(
                f"observation keys {sorted(extra)} are invalid: expected t, "
                "instrument_peg, instrument_ground, rings, pegs"
            )
        ring_d = d.get("rings", {})
        peg_d = d.get("pegs", {})
        ring_obs = []
        for name in sorted(set(rings) | set(ring_d), key=lambda n: (n not in rings, n)):
            r = ring_d.get(name, {})
            ring_obs.append(
                RingObs(
                    name=name,
                    holders=frozenset(r.get("holders", ())),
                    strain=float(r.get("strain", 0.0)),
                    touches_peg=bool(r.get("touches_peg", False)),
                    threaded_on=r.get("threaded_on"),
                    touches_board=bool(r.get("touches_board", False)),
                )
            )
        peg_obs = []
        for name in sorted(set(pegs) | set(peg_d), key=lambda n: (n not in pegs, n)):
            p = peg_d.get(name, {})
            peg_obs.append(
                PegObs(
                    name=name,
                    displacement=float(p.get("displacement", 0.0)),
                    tilt=float(p.get("tilt", 0.0)),
                    broken=bool(p.get("broken", False)),
                )
            )
        return cls(
            time=float(d["t"]),
            instrument_peg=frozenset(tuple(x) for x in d.get("instrument_peg", ())),
            instrument_ground=frozenset(d.get("instrument_ground", ())),
            rings=tuple(ring_obs),
            pegs=tuple(peg_obs),
        )

    def ring(self, name: str) -> RingObs:
        """The ring called name."""
        for r in self.rings:
            if r.name == name:
                return r
        raise ConfigError(
            f"ring={name!r} is invalid: expected one of {[r.name for r in self.rings]}"
        )


def winding_number(points_xy: np.ndarray, centre_xy: np.ndarray) -> float:
    """Winding number of a closed polygon (N, 2) around a point (turns, signed)."""
    v = np.asarray(points_xy, dtype=float) - np.asarray(centre_xy, dtype=float)
    ang = np.arctan2(v[:, 1], v[:, 0])
    d = np.diff(np.append(ang, ang[0]))
    d = (d + math.pi) % (2 * math.pi) - math.pi
    return float(np.sum(d) / (2 * math.pi))


def threaded_on(world, points: np.ndarray) -> str | None:
    """The peg a ring (its centreline points) is threaded on: its loop winds around the peg's axis
    in the board plane and the whole ring lies below the peg's top. None if on no peg."""
    zmax = float(points[:, 2].max())
    cx, cy = points[:, :2].mean(axis=0).tolist()
    xpos = world.data.xpos
    for name in world.peg_names:
        base = xpos[world.pegs[name].body][:2]
        bx, by = base.tolist()
        if not float(np.hypot(cx - bx, cy - by)) < 2 * B.RING_RADIUS:
            continue  # not near this peg: no need for its top or the winding number
        top, _, _ = world.peg_state(name)
        if zmax < top[2] and abs(winding_number(points[:, :2], base)) > 0.5:
            return name
    return None


def observe(world) -> Observation:
    """Snapshot the world for scoring; clears the world's contact accumulator."""
    touches = world.take_touches()
    arms = world.arm_names
    pegs = world.peg_names
    inst_peg, inst_ground = set(), set()
    ring_peg, ring_board = set(), set()
    for ka, ia, kb, ib in touches:
        if ka == _PEG and kb == _INSTRUMENT:
            inst_peg.add((arms[ib], pegs[ia]))
        elif ka == _BOARD and kb == _INSTRUMENT:
            inst_ground.add(arms[ib])
        elif ka == _PEG and kb == _RING:
            ring_peg.add(ib)
        elif ka == _BOARD and kb == _RING:
            ring_board.add(ib)
    peg_obs = []
    for name in pegs:
        _, tilt, broken = world.peg_state(name)
        peg_obs.append(PegObs(name, world.peg_displacement(name), tilt, broken))
    rings = []
    for i, name in enumerate(world.ring_names):
        rings.append(
            RingObs(
                name=name,
                holders=world.holders(name),
                strain=world.ring_strain(name),
                touches_peg=i in ring_peg,
                threaded_on=threaded_on(world, world.ring_points(name)),
                touches_board=i in ring_board,
            )
        )
    return Observation(
        time=world.time,
        instrument_peg=frozenset(inst_peg),
        instrument_ground=frozenset(inst_ground),
        rings=tuple(rings),
        pegs=tuple(peg_obs),
    )
